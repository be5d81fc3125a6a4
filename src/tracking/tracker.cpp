// Hand tracking (tracking.h; docs/tracking.md): a cv::KalmanFilter per hand, Hungarian assignment
// within a gate, births/deaths with hysteresis, gesture vote with hysteresis, point_at events.

#include "rgbdhand/tracking.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <opencv2/video/tracking.hpp>

#include "rgbdhand/error.h"
#include "tracking/assignment.h"

namespace rgbdhand {

namespace {

constexpr int kState = 6;    // x y z vx vy vz
constexpr int kMeasure = 3;  // x y z

bool Finite(const cv::Point3d& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

double Distance(const cv::Point3d& a, const cv::Point3d& b) { return cv::norm(a - b); }

std::string Range(const char* name, double v, const char* range) {
  return std::string(name) + " must be " + range + " (got " + std::to_string(v) + ")";
}
std::string Range(const char* name, int v, const char* range) {
  return std::string(name) + " must be " + range + " (got " + std::to_string(v) + ")";
}

struct Track {
  cv::KalmanFilter kf;
  int id = 0;
  bool confirmed = false;
  int hits = 0;
  int missed = 0;
  int age = 0;
  int person_id = 0;
  int finger_count = 0;
  int detection_index = -1;
  cv::Point2d px{0, 0};

  // Gesture window: a ring of (label, weight), at most gesture_window entries.
  std::vector<std::pair<std::string, double>> window;
  size_t window_next = 0;
  std::string gesture;          // smoothed
  double gesture_share = 0;
  std::string candidate;        // the vote that differs from `gesture`
  int candidate_run = 0;
  std::string announced;        // gesture of the last gesture_start not yet ended

  // Pointing: the current candidate target, and the last announced one.
  bool aim = false;
  std::string aim_type;
  cv::Point3d aim_mean{0, 0, 0};
  int aim_run = 0;
  int aim_region = -1;
  bool aim_done = false;  // this candidate has been announced (or equals the announced target)
  int no_hit_run = 0;
  bool shown = false;
  std::string shown_type;
  cv::Point3d shown_m{0, 0, 0};

  cv::Point3d Position() const {
    const cv::Mat& s = kf.statePost;
    return {s.at<double>(0), s.at<double>(1), s.at<double>(2)};
  }
  cv::Vec3d Velocity() const {
    const cv::Mat& s = kf.statePost;
    return {s.at<double>(3), s.at<double>(4), s.at<double>(5)};
  }
  double Sigma() const {
    const cv::Mat& p = kf.errorCovPost;
    const double tr = p.at<double>(0, 0) + p.at<double>(1, 1) + p.at<double>(2, 2);
    return std::sqrt(std::max(tr, 0.0) / 3);
  }
};

}  // namespace

std::vector<std::string> TrackerParams::Validate() const {
  std::vector<std::string> e;
  if (!(gate_m > 0 && gate_m <= 5)) e.push_back(Range("gate_m", gate_m, "in (0, 5]"));
  if (!(gate_sigmas >= 0 && gate_sigmas <= 10)) e.push_back(Range("gate_sigmas", gate_sigmas, "in [0, 10]"));
  if (!(max_gate_m >= gate_m && max_gate_m <= 10)) {
    e.push_back(Range("max_gate_m", max_gate_m, ">= gate_m and <= 10"));
  }
  if (!(person_mismatch_m >= 0 && person_mismatch_m <= 1)) {
    e.push_back(Range("person_mismatch_m", person_mismatch_m, "in [0, 1]"));
  }
  if (confirm_hits < 1 || confirm_hits > 100) e.push_back(Range("confirm_hits", confirm_hits, "in 1..100"));
  if (tentative_max_missed < 0 || tentative_max_missed > 100) {
    e.push_back(Range("tentative_max_missed", tentative_max_missed, "in 0..100"));
  }
  if (max_coast_frames < 11 || max_coast_frames > 1000) {
    e.push_back(Range("max_coast_frames", max_coast_frames, "in 11..1000 (a 10-frame dropout must be survived)"));
  }
  if (max_tracks < 1 || max_tracks > 1000) e.push_back(Range("max_tracks", max_tracks, "in 1..1000"));
  if (!(process_noise_accel > 0 && process_noise_accel < 1e4)) {
    e.push_back(Range("process_noise_accel", process_noise_accel, "in (0, 1e4)"));
  }
  if (!(measurement_noise_m > 0 && measurement_noise_m < 10)) {
    e.push_back(Range("measurement_noise_m", measurement_noise_m, "in (0, 10)"));
  }
  if (!(initial_velocity_sigma_mps > 0 && initial_velocity_sigma_mps < 100)) {
    e.push_back(Range("initial_velocity_sigma_mps", initial_velocity_sigma_mps, "in (0, 100)"));
  }
  if (!(nominal_dt_s > 0 && nominal_dt_s <= 1)) e.push_back(Range("nominal_dt_s", nominal_dt_s, "in (0, 1]"));
  if (!(max_dt_s > nominal_dt_s && max_dt_s <= 3600)) {
    e.push_back(Range("max_dt_s", max_dt_s, "> nominal_dt_s and <= 3600"));
  }
  if (gesture_window < 1 || gesture_window > 100) e.push_back(Range("gesture_window", gesture_window, "in 1..100"));
  if (!(gesture_min_share >= 0 && gesture_min_share <= 1)) {
    e.push_back(Range("gesture_min_share", gesture_min_share, "in [0, 1]"));
  }
  if (gesture_min_frames < 1 || gesture_min_frames > 100) {
    e.push_back(Range("gesture_min_frames", gesture_min_frames, "in 1..100"));
  }
  if (point_at_min_frames < 1 || point_at_min_frames > 1000) {
    e.push_back(Range("point_at_min_frames", point_at_min_frames, "in 1..1000"));
  }
  if (!(point_at_radius_m > 0 && point_at_radius_m <= 10)) {
    e.push_back(Range("point_at_radius_m", point_at_radius_m, "in (0, 10]"));
  }
  return e;
}

TrackerDetection DetectionFromHand(const HandObservation& hand, std::optional<PointingTarget> pointing) {
  TrackerDetection d;
  d.position_m = hand.metric ? hand.palm_center_m : cv::Point3d(kNaN, kNaN, kNaN);
  d.position_px = hand.palm_center_px;
  d.person_id = hand.person_id;
  d.gesture = hand.gesture;
  d.gesture_confidence = hand.gesture_confidence;
  d.finger_count = hand.finger_count;
  d.pointing = std::move(pointing);
  return d;
}

struct HandTracker::Impl {
  TrackerParams params;
  std::vector<Track> tracks;
  int next_id = 1;
  bool have_last = false;
  int last_frame = 0;
  int64_t last_timestamp_us = 0;

  void SetModel(Track& t, double dt) const {
    cv::Mat& f = t.kf.transitionMatrix;
    cv::setIdentity(f);
    for (int i = 0; i < 3; ++i) f.at<double>(i, i + 3) = dt;
    // Discrete white-noise acceleration: per axis q^2 [dt^4/4 dt^3/2; dt^3/2 dt^2].
    const double q2 = params.process_noise_accel * params.process_noise_accel;
    cv::Mat& q = t.kf.processNoiseCov;
    q.setTo(0);
    for (int i = 0; i < 3; ++i) {
      q.at<double>(i, i) = q2 * dt * dt * dt * dt / 4;
      q.at<double>(i, i + 3) = q.at<double>(i + 3, i) = q2 * dt * dt * dt / 2;
      q.at<double>(i + 3, i + 3) = q2 * dt * dt;
    }
  }

  Track NewTrack(const TrackerDetection& d) const {
    Track t;
    t.kf.init(kState, kMeasure, 0, CV_64F);
    t.kf.measurementMatrix.setTo(0);
    for (int i = 0; i < 3; ++i) t.kf.measurementMatrix.at<double>(i, i) = 1;
    cv::setIdentity(t.kf.measurementNoiseCov, cv::Scalar::all(params.measurement_noise_m * params.measurement_noise_m));
    t.kf.errorCovPost.setTo(0);
    const double pv = params.initial_velocity_sigma_mps * params.initial_velocity_sigma_mps;
    for (int i = 0; i < 3; ++i) {
      t.kf.errorCovPost.at<double>(i, i) = params.measurement_noise_m * params.measurement_noise_m;
      t.kf.errorCovPost.at<double>(i + 3, i + 3) = pv;
    }
    t.kf.statePost.setTo(0);
    t.kf.statePost.at<double>(0) = d.position_m.x;
    t.kf.statePost.at<double>(1) = d.position_m.y;
    t.kf.statePost.at<double>(2) = d.position_m.z;
    t.kf.statePost.copyTo(t.kf.statePre);
    t.window.reserve(size_t(params.gesture_window));
    return t;
  }

  double Gate(const Track& t) const {
    return std::min(params.max_gate_m, params.gate_m + params.gate_sigmas * t.Sigma());
  }

  /// Confidence-weighted vote over the window: (winner or "", winner's share of the weight).
  std::pair<std::string, double> Vote(const Track& t) const {
    double total = 0;
    for (const auto& [label, w] : t.window) total += w;
    const bool counts = !(total > 0);  // all weights zero: plain counts
    if (counts) total = double(t.window.size());
    std::vector<std::pair<std::string, double>> sums;
    for (const auto& [label, w] : t.window) {
      if (label.empty()) continue;
      // By reference to a plain variable: clang 14 cannot capture a structured binding (C++20 P1091).
      const std::string& name = label;
      auto it = std::find_if(sums.begin(), sums.end(), [&name](const auto& s) { return s.first == name; });
      if (it == sums.end()) {
        sums.emplace_back(label, 0);
        it = sums.end() - 1;
      }
      it->second += counts ? 1 : w;
    }
    std::pair<std::string, double> best{"", 0};
    for (const auto& s : sums) {
      if (s.second > best.second) best = s;  // ties: the label seen first in the window
    }
    if (!(total > 0)) return {"", 0};
    best.second /= total;
    if (best.first.empty() || best.second < params.gesture_min_share) return {"", 0};
    return best;
  }

  double Share(const Track& t, const std::string& label) const {
    if (label.empty()) return 0;
    double total = 0, mine = 0, n = 0;
    for (const auto& [l, w] : t.window) {
      total += w;
      if (l == label) {
        mine += w;
        ++n;
      }
    }
    if (!(total > 0)) return t.window.empty() ? 0 : n / double(t.window.size());
    return mine / total;
  }

  void UpdateGesture(Track& t, const TrackerDetection& d) const {
    const double w = std::isfinite(d.gesture_confidence) ? std::clamp(d.gesture_confidence, 0.0, 1.0) : 0.0;
    std::pair<std::string, double> entry{d.gesture, d.gesture.empty() ? 0.0 : w};
    if (t.window.size() < size_t(params.gesture_window)) {
      t.window.push_back(std::move(entry));
    } else {
      t.window[t.window_next] = std::move(entry);
    }
    t.window_next = (t.window_next + 1) % size_t(params.gesture_window);

    const std::string vote = Vote(t).first;
    if (vote == t.gesture) {
      t.candidate.clear();
      t.candidate_run = 0;
    } else {
      if (vote == t.candidate && t.candidate_run > 0) {
        ++t.candidate_run;
      } else {
        t.candidate = vote;
        t.candidate_run = 1;
      }
      if (t.candidate_run >= params.gesture_min_frames) {
        t.gesture = vote;
        t.candidate.clear();
        t.candidate_run = 0;
      }
    }
    t.gesture_share = Share(t, t.gesture);
  }

  void UpdatePointing(Track& t, const TrackerDetection& d) const {
    const bool hit = d.pointing && d.pointing->hit_m && Finite(*d.pointing->hit_m);
    if (!hit) {
      t.aim = false;
      t.aim_run = 0;
      t.aim_done = false;
      // The announced target is forgotten once the hand has stopped pointing at anything for a
      // while, so pointing at it again later is a new point_at.
      if (++t.no_hit_run >= params.point_at_min_frames) t.shown = false;
      return;
    }
    t.no_hit_run = 0;
    const cv::Point3d p = *d.pointing->hit_m;
    const std::string& type = d.pointing->target;
    if (t.aim && type == t.aim_type && Distance(p, t.aim_mean) <= params.point_at_radius_m) {
      ++t.aim_run;
      // Running mean over at most point_at_min_frames hits: follows a slowly drifting aim.
      const double n = double(std::min(t.aim_run, params.point_at_min_frames));
      t.aim_mean += (p - t.aim_mean) * (1.0 / n);
    } else {
      t.aim = true;
      t.aim_type = type;
      t.aim_mean = p;
      t.aim_run = 1;
      t.aim_done = false;
    }
    t.aim_region = d.pointing->region_id;
  }

  TrackEvent Event(const char* type, const Track& t, int frame, int64_t ts) const {
    TrackEvent e;
    e.type = type;
    e.track_id = t.id;
    e.frame = frame;
    e.timestamp_us = ts;
    e.position_m = t.Position();
    return e;
  }

  /// gesture_start / gesture_end / point_at of a confirmed track.
  void Announce(Track& t, int frame, int64_t ts, std::vector<TrackEvent>& events) const {
    if (!t.confirmed) return;
    if (t.announced != t.gesture) {
      if (!t.announced.empty()) {
        TrackEvent e = Event("gesture_end", t, frame, ts);
        e.gesture = t.announced;
        events.push_back(std::move(e));
      }
      if (!t.gesture.empty()) {
        TrackEvent e = Event("gesture_start", t, frame, ts);
        e.gesture = t.gesture;
        events.push_back(std::move(e));
      }
      t.announced = t.gesture;
    }
    if (t.aim && !t.aim_done && t.aim_run >= params.point_at_min_frames) {
      t.aim_done = true;
      const bool same = t.shown && t.shown_type == t.aim_type && Distance(t.shown_m, t.aim_mean) <= params.point_at_radius_m;
      if (!same) {
        TrackEvent e = Event("point_at", t, frame, ts);
        e.gesture = t.gesture;
        e.target_m = t.aim_mean;
        e.region_id = t.aim_region;
        e.target = t.aim_type;
        events.push_back(std::move(e));
      }
      t.shown = true;
      t.shown_type = t.aim_type;
      t.shown_m = t.aim_mean;
    }
  }

  void End(Track& t, int frame, int64_t ts, std::vector<TrackEvent>& events) const {
    if (!t.confirmed) return;
    if (!t.announced.empty()) {
      TrackEvent e = Event("gesture_end", t, frame, ts);
      e.gesture = t.announced;
      events.push_back(std::move(e));
      t.announced.clear();
    }
    events.push_back(Event("track_end", t, frame, ts));
  }

  void Confirm(Track& t, int frame, int64_t ts, std::vector<TrackEvent>& events) {
    if (t.confirmed || t.hits < params.confirm_hits) return;
    t.confirmed = true;
    t.id = next_id++;
    events.push_back(Event("track_start", t, frame, ts));
  }

  void Absorb(Track& t, const TrackerDetection& d, int index) const {
    t.detection_index = index;
    t.px = d.position_px;
    if (d.person_id != 0) t.person_id = d.person_id;
    t.finger_count = d.finger_count;
    UpdateGesture(t, d);
    UpdatePointing(t, d);
  }
};

HandTracker::HandTracker(TrackerParams params) : impl_(std::make_unique<Impl>()) {
  ThrowIfInvalid(params.Validate(), "HandTracker: invalid TrackerParams");
  impl_->params = std::move(params);
}

HandTracker::~HandTracker() = default;
HandTracker::HandTracker(HandTracker&&) noexcept = default;
HandTracker& HandTracker::operator=(HandTracker&&) noexcept = default;

const TrackerParams& HandTracker::params() const { return impl_->params; }

int HandTracker::live_tracks() const { return int(impl_->tracks.size()); }

void HandTracker::Reset() {
  impl_->tracks.clear();
  impl_->next_id = 1;
  impl_->have_last = false;
}

std::vector<TrackEvent> HandTracker::Finish(int frame_index, int64_t timestamp_us) {
  std::vector<TrackEvent> events;
  for (Track& t : impl_->tracks) impl_->End(t, frame_index, timestamp_us, events);
  impl_->tracks.clear();
  impl_->have_last = false;
  return events;
}

TrackerUpdate HandTracker::Update(int frame_index, int64_t timestamp_us,
                                  const std::vector<TrackerDetection>& detections) {
  Impl& s = *impl_;
  const TrackerParams& p = s.params;
  TrackerUpdate out;
  out.frame = frame_index;
  out.timestamp_us = timestamp_us;

  // --- time step ---
  int elapsed = 1;
  double dt = p.nominal_dt_s;
  out.dt_nominal = true;
  if (s.have_last) {
    const int64_t df = int64_t(frame_index) - int64_t(s.last_frame);
    if (df > 1) elapsed = int(std::min<int64_t>(df, int64_t(p.max_coast_frames) + 1));
    int64_t step_us = 0;
    const bool overflow = __builtin_sub_overflow(timestamp_us, s.last_timestamp_us, &step_us);
    const double step_s = overflow ? -1.0 : double(step_us) * 1e-6;
    if (step_s > 0 && step_s <= p.max_dt_s) {
      dt = step_s;
      out.dt_nominal = false;
    } else {
      dt = p.nominal_dt_s * elapsed;
    }
  }
  s.have_last = true;
  s.last_frame = frame_index;
  s.last_timestamp_us = timestamp_us;
  out.dt_s = dt;
  out.frames_elapsed = elapsed;

  // --- predict ---
  for (Track& t : s.tracks) {
    s.SetModel(t, dt);
    t.kf.predict();  // also copies the prediction into statePost / errorCovPost
    t.detection_index = -1;
  }

  // --- assign ---
  std::vector<int> valid;
  for (size_t i = 0; i < detections.size(); ++i) {
    if (Finite(detections[i].position_m)) valid.push_back(int(i));
  }
  const int rows = int(s.tracks.size()), cols = int(valid.size());
  const double forbidden = 1e30;
  std::vector<double> cost(size_t(rows) * size_t(cols), forbidden);
  for (int r = 0; r < rows; ++r) {
    const Track& t = s.tracks[size_t(r)];
    const cv::Point3d at = t.Position();
    const double gate = s.Gate(t);
    for (int c = 0; c < cols; ++c) {
      const TrackerDetection& d = detections[size_t(valid[size_t(c)])];
      const double dist = Distance(at, d.position_m);
      if (!(dist <= gate)) continue;
      double v = dist;
      if (t.missed > 0 && t.person_id != 0 && d.person_id != 0 && t.person_id != d.person_id) v += p.person_mismatch_m;
      cost[size_t(r) * size_t(cols) + size_t(c)] = v;
    }
  }
  const std::vector<int> match = internal::SolveAssignment(cost, rows, cols, forbidden);

  // --- correct matched, coast the rest ---
  std::vector<char> used(size_t(cols), 0);
  for (int r = 0; r < rows; ++r) {
    Track& t = s.tracks[size_t(r)];
    t.age += elapsed;
    const int c = match[size_t(r)];
    if (c >= 0) {
      used[size_t(c)] = 1;
      const int index = valid[size_t(c)];
      const TrackerDetection& d = detections[size_t(index)];
      const cv::Mat z = (cv::Mat_<double>(3, 1) << d.position_m.x, d.position_m.y, d.position_m.z);
      t.kf.correct(z);
      ++t.hits;
      t.missed = 0;
      s.Absorb(t, d, index);
      s.Confirm(t, frame_index, timestamp_us, out.events);
    } else {
      t.missed += elapsed;
    }
    s.Announce(t, frame_index, timestamp_us, out.events);
  }

  // --- deaths ---
  std::vector<Track> alive;
  alive.reserve(s.tracks.size() + valid.size());
  for (Track& t : s.tracks) {
    const int limit = t.confirmed ? p.max_coast_frames : p.tentative_max_missed;
    if (t.missed > limit) {
      s.End(t, frame_index, timestamp_us, out.events);
    } else {
      alive.push_back(std::move(t));
    }
  }
  s.tracks = std::move(alive);

  // --- births ---
  for (int c = 0; c < cols; ++c) {
    if (used[size_t(c)] || int(s.tracks.size()) >= p.max_tracks) continue;
    const int index = valid[size_t(c)];
    const TrackerDetection& d = detections[size_t(index)];
    Track t = s.NewTrack(d);
    t.hits = 1;
    s.Absorb(t, d, index);
    s.Confirm(t, frame_index, timestamp_us, out.events);
    s.Announce(t, frame_index, timestamp_us, out.events);
    s.tracks.push_back(std::move(t));
  }

  // --- report ---
  out.detection_track_ids.assign(detections.size(), 0);
  for (const Track& t : s.tracks) {
    TrackState st;
    st.id = t.id;
    st.position_m = t.Position();
    st.velocity_mps = t.Velocity();
    st.position_sigma_m = t.Sigma();
    st.position_px = t.px;
    st.confirmed = t.confirmed;
    st.coasting = t.detection_index < 0;
    st.hits = t.hits;
    st.missed = t.missed;
    st.age = t.age;
    st.person_id = t.person_id;
    st.gesture = t.gesture;
    st.gesture_confidence = t.gesture_share;
    st.finger_count = t.finger_count;
    st.detection_index = t.detection_index;
    if (t.detection_index >= 0 && t.confirmed) out.detection_track_ids[size_t(t.detection_index)] = t.id;
    out.tracks.push_back(std::move(st));
  }
  std::stable_sort(out.tracks.begin(), out.tracks.end(), [](const TrackState& a, const TrackState& b) {
    if (a.confirmed != b.confirmed) return a.confirmed;
    return a.id < b.id;
  });
  return out;
}

}  // namespace rgbdhand
