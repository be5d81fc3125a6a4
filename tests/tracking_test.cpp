// Tracking (issue 8): the Kalman tracker, its events and the tracking evaluation, on synthetic
// detections with exact truth (no files). Noise comes from seeded cv::RNG.

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "rgbdhand/error.h"
#include "rgbdhand/tracking.h"
#include "rgbdhand/tracking_eval.h"
#include "rgbdhand/tracking_json.h"
// The private assignment solver, checked against brute force.
#include "../src/tracking/assignment.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;

constexpr int64_t kFrameUs = 33333;

TrackerDetection Det(const cv::Point3d& p, int person = 0, std::string gesture = "", double confidence = 1) {
  TrackerDetection d;
  d.position_m = p;
  d.position_px = {p.x * 1000, p.y * 1000};
  d.person_id = person;
  d.gesture = std::move(gesture);
  d.gesture_confidence = confidence;
  return d;
}

/// Feeds a tracker frame by frame at 30 fps.
struct Runner {
  explicit Runner(TrackerParams params = {}) : tracker(params) {}
  TrackerUpdate Step(const std::vector<TrackerDetection>& dets) {
    TrackerUpdate u = tracker.Update(frame, frame * kFrameUs, dets);
    for (const TrackEvent& e : u.events) events.push_back(e);
    ++frame;
    return u;
  }
  int Count(const std::string& type) const {
    return int(std::count_if(events.begin(), events.end(), [&](const TrackEvent& e) { return e.type == type; }));
  }
  HandTracker tracker;
  int frame = 0;
  std::vector<TrackEvent> events;
};

const TrackState* FindTrack(const TrackerUpdate& u, int id) {
  for (const TrackState& t : u.tracks) {
    if (t.id == id) return &t;
  }
  return nullptr;
}

/// A scene of hands with known trajectories; detections = truth + noise, in shuffled order.
struct Scene {
  struct Hand {
    int id;
    int person;
    cv::Point3d start;
    cv::Point3d velocity;   // m/s
    cv::Point3d amplitude;  // sinusoidal wobble, m
    double period_s;
  };
  std::vector<Hand> hands;
  double noise_m = 0.004;

  cv::Point3d At(const Hand& h, int frame) const {
    const double t = frame * kFrameUs * 1e-6;
    const double w = 2 * CV_PI * t / h.period_s;
    return h.start + h.velocity * t + cv::Point3d(h.amplitude.x * std::sin(w), h.amplitude.y * std::cos(w),
                                                  h.amplitude.z * std::sin(w));
  }
};

/// Runs a scene for `frames`; frames in [drop_begin, drop_end) have no detections. Returns the eval
/// summary and, per truth hand, the set of track ids it was matched to.
struct SceneResult {
  TrackingEvalSummary summary;
  std::map<int, std::set<int>> ids_per_hand;
  std::map<int, int> id_before_drop, id_after_drop;
};

SceneResult RunScene(const Scene& scene, int frames, int drop_begin = -1, int drop_end = -1, uint64_t seed = 7) {
  cv::RNG rng(seed);
  Runner run;
  TrackingEvaluator eval;
  SceneResult r;
  for (int f = 0; f < frames; ++f) {
    std::vector<TrackerDetection> dets;
    std::vector<TruthHandPosition> truth;
    for (const Scene::Hand& h : scene.hands) {
      const cv::Point3d p = scene.At(h, f);
      truth.push_back({h.id, p, true});
      const cv::Point3d n(rng.gaussian(scene.noise_m), rng.gaussian(scene.noise_m), rng.gaussian(scene.noise_m));
      dets.push_back(Det(p + n, h.person));
    }
    const bool dropped = f >= drop_begin && f < drop_end;
    if (dropped) dets.clear();
    // Detections in a different order each frame: the tracker must not rely on it.
    for (size_t i = dets.size(); i > 1; --i) std::swap(dets[i - 1], dets[size_t(rng.uniform(0, int(i)))]);
    const TrackerUpdate u = run.Step(dets);
    truth = MarkObserved(truth, dets, 0.05);
    eval.Add({f, truth, ReportedTracks(u)});
    for (size_t i = 0; i < dets.size(); ++i) {
      if (u.detection_track_ids[i] == 0) continue;
      // Which truth hand is this detection? The nearest.
      int best = 0;
      double best_d = 1e9;
      for (const TruthHandPosition& t : truth) {
        const double d = cv::norm(t.position_m - dets[i].position_m);
        if (d < best_d) best_d = d, best = t.id;
      }
      r.ids_per_hand[best].insert(u.detection_track_ids[i]);
      if (f == drop_begin - 1) r.id_before_drop[best] = u.detection_track_ids[i];
      if (f == drop_end) r.id_after_drop[best] = u.detection_track_ids[i];
    }
  }
  r.summary = eval.Summary();
  return r;
}

Scene TwoPeopleFourHands() {
  Scene s;
  // Person 1 on the left, person 2 on the right, two hands each, 0.4 m apart, each waving on its
  // own period (up to ~0.3 m/s, ~1 m/s^2): the hands stay >= 0.2 m apart.
  s.hands = {{1, 1, {-0.6, 0.0, 1.5}, {0, 0, 0}, {0.08, 0.10, 0.05}, 2.0},
             {2, 1, {-0.2, 0.0, 1.6}, {0, 0, 0}, {0.10, 0.08, 0.04}, 2.5},
             {3, 2, {0.2, 0.05, 1.8}, {0, 0, 0}, {0.09, 0.12, 0.05}, 1.7},
             {4, 2, {0.6, 0.05, 1.9}, {0, 0, 0}, {0.07, 0.09, 0.06}, 2.2}};
  return s;
}

TEST(Tracker, ConstantVelocityTargetsKeepStableIds) {
  cv::RNG rng(1);
  Runner run;
  const std::vector<cv::Point3d> start = {{-0.5, 0, 1.5}, {0.0, 0.3, 2.0}, {0.5, -0.2, 1.2}};
  const std::vector<cv::Point3d> vel = {{0.3, 0, 0}, {0, -0.2, 0.1}, {-0.1, 0.1, 0.3}};
  std::vector<int> ids(3, 0);
  TrackerUpdate u;
  for (int f = 0; f < 120; ++f) {
    std::vector<TrackerDetection> dets;
    for (size_t i = 0; i < 3; ++i) {
      const cv::Point3d p = start[i] + vel[i] * (f * kFrameUs * 1e-6);
      dets.push_back(Det(p + cv::Point3d(rng.gaussian(0.003), rng.gaussian(0.003), rng.gaussian(0.003))));
    }
    u = run.Step(dets);
    if (f < 2) {
      EXPECT_THAT(u.detection_track_ids, ::testing::Each(0)) << "frame " << f;
      continue;
    }
    for (size_t i = 0; i < 3; ++i) {
      if (f == 2) {
        ids[i] = u.detection_track_ids[i];
        EXPECT_GT(ids[i], 0);
      }
      EXPECT_EQ(u.detection_track_ids[i], ids[i]) << "frame " << f << " hand " << i;
    }
  }
  EXPECT_EQ(std::set<int>(ids.begin(), ids.end()).size(), 3u);
  EXPECT_EQ(run.Count("track_start"), 3);
  for (size_t i = 0; i < 3; ++i) {
    const TrackState* t = FindTrack(u, ids[i]);
    ASSERT_NE(t, nullptr);
    const cv::Point3d truth = start[i] + vel[i] * (119 * kFrameUs * 1e-6);
    EXPECT_LT(cv::norm(t->position_m - truth), 0.01);
    EXPECT_LT(cv::norm(t->velocity_mps - cv::Vec3d(vel[i].x, vel[i].y, vel[i].z)), 0.06);
    EXPECT_FALSE(t->coasting);
    EXPECT_EQ(t->hits, 120);
    EXPECT_LT(t->position_sigma_m, 0.02);
  }
}

TEST(Tracker, TwoPeopleFourHandsNoIdSwitch) {
  const SceneResult r = RunScene(TwoPeopleFourHands(), 600);
  EXPECT_EQ(r.summary.id_switches, 0);
  EXPECT_EQ(r.summary.id_changes_after_loss, 0);
  EXPECT_EQ(r.summary.false_tracks, 0);
  EXPECT_EQ(r.summary.misses, 4 * 2);  // the two unconfirmed frames of each hand
  EXPECT_GT(r.summary.mota, 0.99);
  EXPECT_LT(r.summary.motp_m, 0.01);
  ASSERT_EQ(r.ids_per_hand.size(), 4u);
  for (const auto& [hand, ids] : r.ids_per_hand) EXPECT_EQ(ids.size(), 1u) << "hand " << hand;
  EXPECT_EQ(r.summary.distinct_track_ids, 4);
}

TEST(Tracker, CrossingFarApartInDepthNoIdSwitch) {
  // Two hands whose image paths cross, 0.4 m apart in depth.
  Scene s;
  s.hands = {{1, 1, {-0.4, 0, 1.4}, {0.4, 0, 0}, {0, 0, 0}, 1}, {2, 2, {0.4, 0, 1.8}, {-0.4, 0, 0}, {0, 0, 0}, 1}};
  const SceneResult r = RunScene(s, 60);
  EXPECT_EQ(r.summary.id_switches, 0);
  for (const auto& [hand, ids] : r.ids_per_hand) EXPECT_EQ(ids.size(), 1u) << "hand " << hand;
}

TEST(Tracker, TenFrameDropoutKeepsIds) {
  // At several phases of the hands' waving (the prediction over the dropout is a straight line
  // while the hands curve) and noise seeds.
  for (int begin : {30, 50, 77, 101, 140}) {
    for (uint64_t seed : {7u, 8u, 9u}) {
      SCOPED_TRACE("dropout at " + std::to_string(begin) + ", seed " + std::to_string(seed));
      const SceneResult r = RunScene(TwoPeopleFourHands(), begin + 40, begin, begin + 10, seed);
      ASSERT_EQ(r.id_before_drop.size(), 4u);
      EXPECT_EQ(r.id_before_drop, r.id_after_drop);
      EXPECT_EQ(r.summary.dropouts, 4);
      EXPECT_EQ(r.summary.recovered, 4);
      EXPECT_EQ(r.summary.id_switches, 0);
      for (const auto& [hand, ids] : r.ids_per_hand) EXPECT_EQ(ids.size(), 1u) << "hand " << hand;
    }
  }
}

TEST(Tracker, DroppedFrameIndicesCountAsMissed) {
  // The caller skips 10 frames entirely (no Update): the frame-index gap is coasting.
  Runner run;
  const cv::Point3d a(0, 0, 1.5), v(0.3, 0, 0);
  int id = 0;
  for (int f = 0; f < 80; ++f) {
    if (f >= 30 && f < 40) continue;
    const TrackerUpdate u = run.tracker.Update(f, f * kFrameUs, {Det(a + v * (f * kFrameUs * 1e-6))});
    if (f == 40) {
      EXPECT_EQ(u.frames_elapsed, 11);
      EXPECT_FALSE(u.dt_nominal);
      EXPECT_NEAR(u.dt_s, 11 * kFrameUs * 1e-6, 1e-9);
    }
    if (f == 5) id = u.detection_track_ids[0];
    if (f >= 5) {
      EXPECT_EQ(u.detection_track_ids[0], id) << "frame " << f;
    }
  }
  EXPECT_GT(id, 0);
}

TEST(Tracker, AssignmentIsGloballyOptimalNotGreedy) {
  // Two still hands at x = 0 and 0.15; both move right by ~0.15 m. Greedy nearest-first would give
  // the 0.14 detection to the second track (0.01 away) and leave the first without a match (0.30 is
  // outside its gate); the optimal assignment matches both.
  Runner run;
  TrackerUpdate u;
  for (int i = 0; i < 10; ++i) u = run.Step({Det({0, 0, 1.5}), Det({0.15, 0, 1.5})});
  const int id0 = u.detection_track_ids[0], id1 = u.detection_track_ids[1];
  u = run.Step({Det({0.30, 0, 1.5}), Det({0.14, 0, 1.5})});
  EXPECT_EQ(u.detection_track_ids[1], id0);
  EXPECT_EQ(u.detection_track_ids[0], id1);
  EXPECT_EQ(run.tracker.live_tracks(), 2);
}

TEST(Tracker, MissingHandCoastsAndReturnsWithItsId) {
  Runner run;
  const cv::Point3d a(-0.3, 0, 1.5), b(0.3, 0, 1.5), vb(0, 0.2, 0);
  int id_a = 0, id_b = 0;
  for (int f = 0; f < 40; ++f) {
    const cv::Point3d pb = b + vb * (f * kFrameUs * 1e-6);
    const bool b_missing = f >= 15 && f < 27;  // 12 frames
    std::vector<TrackerDetection> dets = {Det(a)};
    if (!b_missing) dets.push_back(Det(pb));
    const TrackerUpdate u = run.Step(dets);
    if (f == 10) {
      id_a = u.detection_track_ids[0];
      id_b = u.detection_track_ids[1];
    }
    if (f < 10) continue;
    EXPECT_EQ(u.detection_track_ids[0], id_a);
    const TrackState* tb = FindTrack(u, id_b);
    ASSERT_NE(tb, nullptr) << "frame " << f;
    if (b_missing) {
      EXPECT_TRUE(tb->coasting);
      EXPECT_EQ(tb->missed, f - 14);
      EXPECT_EQ(tb->detection_index, -1);
      EXPECT_LT(cv::norm(tb->position_m - pb), 0.03) << "prediction, frame " << f;
    } else {
      EXPECT_FALSE(tb->coasting);
      EXPECT_EQ(u.detection_track_ids[1], id_b) << "frame " << f;
    }
  }
  EXPECT_NE(id_a, id_b);
  EXPECT_EQ(run.Count("track_start"), 2);
  EXPECT_EQ(run.Count("track_end"), 0);
}

TEST(Tracker, BirthNeedsConfirmHits) {
  Runner run(TrackerParams{.confirm_hits = 3});
  const cv::Point3d p(0, 0, 1);
  TrackerUpdate u = run.Step({Det(p)});
  EXPECT_EQ(u.detection_track_ids, std::vector<int>{0});
  ASSERT_EQ(u.tracks.size(), 1u);
  EXPECT_FALSE(u.tracks[0].confirmed);
  EXPECT_EQ(u.tracks[0].id, 0);
  u = run.Step({Det(p)});
  EXPECT_EQ(u.detection_track_ids, std::vector<int>{0});
  EXPECT_EQ(run.Count("track_start"), 0);
  u = run.Step({Det(p)});
  EXPECT_EQ(u.detection_track_ids, std::vector<int>{1});
  EXPECT_TRUE(u.tracks[0].confirmed);
  EXPECT_EQ(u.tracks[0].hits, 3);
  ASSERT_EQ(u.events.size(), 1u);
  EXPECT_EQ(u.events[0].type, "track_start");
  EXPECT_EQ(u.events[0].track_id, 1);
  EXPECT_EQ(u.events[0].frame, 2);

  // A one-frame false detection never gets an id and dies silently.
  u = run.Step({Det(p), Det({1, 1, 2})});
  EXPECT_EQ(u.detection_track_ids, (std::vector<int>{1, 0}));
  EXPECT_EQ(run.tracker.live_tracks(), 2);
  for (int i = 0; i < 3; ++i) u = run.Step({Det(p)});
  EXPECT_EQ(run.tracker.live_tracks(), 1);
  EXPECT_EQ(run.Count("track_start"), 1);
  EXPECT_EQ(run.Count("track_end"), 0);
}

TEST(Tracker, ConfirmHitsOneConfirmsAtBirth) {
  Runner run(TrackerParams{.confirm_hits = 1});
  const TrackerUpdate u = run.Step({Det({0, 0, 1})});
  EXPECT_EQ(u.detection_track_ids, std::vector<int>{1});
  EXPECT_EQ(run.Count("track_start"), 1);
}

TEST(Tracker, DeathAfterMaxCoastFrames) {
  Runner run(TrackerParams{.max_coast_frames = 15});
  for (int i = 0; i < 5; ++i) run.Step({Det({0, 0, 1})});
  for (int missed = 1; missed <= 15; ++missed) {
    const TrackerUpdate u = run.Step({});
    ASSERT_EQ(u.tracks.size(), 1u) << "missed " << missed;
    EXPECT_EQ(u.tracks[0].missed, missed);
    EXPECT_TRUE(u.tracks[0].coasting);
  }
  const TrackerUpdate u = run.Step({});
  EXPECT_TRUE(u.tracks.empty());
  ASSERT_EQ(u.events.size(), 1u);
  EXPECT_EQ(u.events[0].type, "track_end");
  EXPECT_EQ(u.events[0].track_id, 1);
  run.Step({});
  EXPECT_EQ(run.Count("track_end"), 1);
  EXPECT_EQ(run.tracker.live_tracks(), 0);
  // A new hand gets a new id.
  for (int i = 0; i < 3; ++i) run.Step({Det({0, 0, 1})});
  EXPECT_EQ(run.events.back().type, "track_start");
  EXPECT_EQ(run.events.back().track_id, 2);
}

TEST(Tracker, DuplicatedAndDecreasingTimestampsStayFinite) {
  HandTracker tracker;
  const std::vector<int64_t> stamps = {0,         33333,      33333,      33333,  0,      -1000000, 66666,
                                       100000000, 100033333, 100033333, 5,      std::numeric_limits<int64_t>::max(),
                                       std::numeric_limits<int64_t>::min(), 7, 40000, 73333};
  const std::vector<bool> nominal = {true, false, true, true, true, true, true,
                                     true, false, true, true, true, true, true, false, false};
  int id = 0;
  for (size_t i = 0; i < stamps.size(); ++i) {
    const cv::Point3d p(0.01 * double(i), 0, 1.2);
    const TrackerUpdate u = tracker.Update(int(i), stamps[i], {Det(p), Det({0.5, 0, 1.5})});
    EXPECT_EQ(u.dt_nominal, nominal[i]) << "step " << i;
    EXPECT_GT(u.dt_s, 0);
    EXPECT_LE(u.dt_s, 1.0);
    for (const TrackState& t : u.tracks) {
      EXPECT_TRUE(std::isfinite(t.position_m.x) && std::isfinite(t.position_m.y) && std::isfinite(t.position_m.z));
      EXPECT_TRUE(std::isfinite(cv::norm(t.velocity_mps))) << "step " << i;
      EXPECT_TRUE(std::isfinite(t.position_sigma_m));
      EXPECT_LT(cv::norm(t.velocity_mps), 10) << "step " << i;
    }
    if (i == 2) id = u.detection_track_ids[0];
    if (i >= 2) {
      EXPECT_EQ(u.detection_track_ids[0], id) << "step " << i;
    }
  }
  EXPECT_GT(id, 0);
  // Repeated frame indices too.
  for (int i = 0; i < 5; ++i) {
    const TrackerUpdate u = tracker.Update(3, 33333, {Det({0.15, 0, 1.2})});
    EXPECT_EQ(u.frames_elapsed, 1);
    EXPECT_EQ(u.detection_track_ids[0], id);
  }
}

TEST(Tracker, NanDetectionIgnored) {
  Runner run;
  TrackerUpdate u;
  for (int i = 0; i < 5; ++i) {
    u = run.Step({Det({kNaN, 0, 1}), Det({0, 0, 1}), Det({0.2, std::numeric_limits<double>::infinity(), 1})});
  }
  EXPECT_EQ(u.detection_track_ids, (std::vector<int>{0, 1, 0}));
  EXPECT_EQ(run.tracker.live_tracks(), 1);
  ASSERT_EQ(u.tracks.size(), 1u);
  EXPECT_EQ(u.tracks[0].detection_index, 1);
  EXPECT_TRUE(std::isfinite(u.tracks[0].position_m.x));
}

TEST(Tracker, GestureSmoothingOneNoisyFrameDoesNotFlip) {
  Runner run(TrackerParams{.gesture_window = 9, .gesture_min_frames = 3});
  const cv::Point3d p(0, 0, 1);
  std::vector<std::string> smoothed;
  auto feed = [&](const std::string& g, double conf, int n) {
    for (int i = 0; i < n; ++i) smoothed.push_back(run.Step({Det(p, 1, g, conf)}).tracks[0].gesture);
  };
  feed("open", 0.9, 20);
  feed("fist", 1.0, 1);  // one noisy frame
  feed("open", 0.9, 10);
  feed("", 0, 1);         // one unclassified frame
  feed("open", 0.6, 5);
  EXPECT_EQ(smoothed[1], "");  // not before gesture_min_frames
  for (size_t i = 3; i < smoothed.size(); ++i) EXPECT_EQ(smoothed[i], "open") << "frame " << i;
  EXPECT_EQ(run.Count("gesture_start"), 1);
  EXPECT_EQ(run.Count("gesture_end"), 0);

  feed("fist", 0.8, 20);
  EXPECT_EQ(smoothed.back(), "fist");
  EXPECT_EQ(run.Count("gesture_start"), 2);
  EXPECT_EQ(run.Count("gesture_end"), 1);
  // Order: gesture_end open, then gesture_start fist, in the same frame.
  std::vector<TrackEvent> g;
  for (const TrackEvent& e : run.events) {
    if (e.type.rfind("gesture", 0) == 0) g.push_back(e);
  }
  ASSERT_EQ(g.size(), 3u);
  EXPECT_EQ(g[0].gesture, "open");
  EXPECT_EQ(g[1].type, "gesture_end");
  EXPECT_EQ(g[1].gesture, "open");
  EXPECT_EQ(g[2].type, "gesture_start");
  EXPECT_EQ(g[2].gesture, "fist");
  EXPECT_EQ(g[1].frame, g[2].frame);
  EXPECT_EQ(g[0].track_id, 1);
  // A low-confidence minority does not win against a confident majority.
  feed("open", 0.1, 4);
  EXPECT_EQ(smoothed.back(), "fist");
  // The track ends: gesture_end before track_end.
  for (int i = 0; i < 20; ++i) run.Step({});
  ASSERT_GE(run.events.size(), 2u);
  EXPECT_EQ(run.events[run.events.size() - 2].type, "gesture_end");
  EXPECT_EQ(run.events[run.events.size() - 2].gesture, "fist");
  EXPECT_EQ(run.events.back().type, "track_end");
  EXPECT_EQ(run.Count("gesture_start"), 2);
  EXPECT_EQ(run.Count("gesture_end"), 2);
}

TEST(Tracker, GestureConfidenceIsTheWindowShare) {
  Runner run(TrackerParams{.gesture_window = 4, .gesture_min_frames = 1});
  TrackerUpdate u;
  for (int i = 0; i < 4; ++i) u = run.Step({Det({0, 0, 1}, 0, "point", 0.5)});
  EXPECT_EQ(u.tracks[0].gesture, "point");
  EXPECT_DOUBLE_EQ(u.tracks[0].gesture_confidence, 1.0);
  u = run.Step({Det({0, 0, 1}, 0, "", 0)});
  EXPECT_EQ(u.tracks[0].gesture, "point");
  EXPECT_DOUBLE_EQ(u.tracks[0].gesture_confidence, 1.0);  // an unclassified frame has no weight
  u = run.Step({Det({0, 0, 1}, 0, "open", 0.5)});
  EXPECT_DOUBLE_EQ(u.tracks[0].gesture_confidence, 2.0 / 3.0);
}

TrackerDetection Pointing(const cv::Point3d& hand, const cv::Point3d& hit, int region, const std::string& what) {
  TrackerDetection d = Det(hand, 1, "point", 0.9);
  PointingTarget t;
  t.origin_m = hand;
  t.direction = cv::normalize(cv::Vec3d(hit.x - hand.x, hit.y - hand.y, hit.z - hand.z));
  t.hit_m = hit;
  t.region_id = region;
  t.target = what;
  d.pointing = t;
  return d;
}

TEST(Tracker, PointAtOnceForAStableTargetAndAgainWhenItChanges) {
  Runner run(TrackerParams{.point_at_min_frames = 5, .point_at_radius_m = 0.1});
  cv::RNG rng(3);
  const cv::Point3d hand(0, 0, 1.2), a(0.5, 0.4, 2.0), b(-0.6, 0.3, 2.2);
  auto jitter = [&] { return cv::Point3d(rng.gaussian(0.01), rng.gaussian(0.01), rng.gaussian(0.01)); };
  for (int i = 0; i < 5; ++i) run.Step({Det(hand, 1, "point", 0.9)});  // confirmed, not pointing at anything
  EXPECT_EQ(run.Count("point_at"), 0);
  for (int i = 0; i < 20; ++i) run.Step({Pointing(hand, a + jitter(), 3, "surface")});
  run.Step({Pointing(hand, b, 4, "surface")});  // one glitch frame
  for (int i = 0; i < 20; ++i) run.Step({Pointing(hand, a + jitter(), 3, "surface")});
  EXPECT_EQ(run.Count("point_at"), 1);
  for (int i = 0; i < 20; ++i) run.Step({Pointing(hand, b + jitter(), 4, "plane")});
  EXPECT_EQ(run.Count("point_at"), 2);
  std::vector<TrackEvent> p;
  for (const TrackEvent& e : run.events) {
    if (e.type == "point_at") p.push_back(e);
  }
  ASSERT_EQ(p.size(), 2u);
  ASSERT_TRUE(p[0].target_m && p[1].target_m);
  EXPECT_LT(cv::norm(*p[0].target_m - a), 0.03);
  EXPECT_LT(cv::norm(*p[1].target_m - b), 0.03);
  EXPECT_EQ(p[0].region_id, 3);
  EXPECT_EQ(p[1].region_id, 4);
  EXPECT_EQ(p[0].target, "surface");
  EXPECT_EQ(p[1].target, "plane");
  EXPECT_EQ(p[0].frame, 5 + 4);  // the fifth frame on the target
  EXPECT_EQ(p[0].gesture, "point");
  // Not pointing for a while, then back at b: a new pointing act, a new event.
  for (int i = 0; i < 10; ++i) run.Step({Det(hand, 1, "point", 0.9)});
  for (int i = 0; i < 10; ++i) run.Step({Pointing(hand, b + jitter(), 4, "plane")});
  EXPECT_EQ(run.Count("point_at"), 3);
}

TEST(Tracker, PrefersSamePersonCoastingTrack) {
  Runner run(TrackerParams{.person_mismatch_m = 0.05});
  const cv::Point3d a(0, 0, 1.5), b(0.1, 0, 1.5);
  TrackerUpdate u;
  for (int i = 0; i < 10; ++i) u = run.Step({Det(a, 1), Det(b, 2)});
  const int id_a = u.detection_track_ids[0], id_b = u.detection_track_ids[1];
  for (int i = 0; i < 5; ++i) run.Step({});
  // Back nearer to b's track but as person 1: a's track.
  u = run.Step({Det({0.06, 0, 1.5}, 1)});
  EXPECT_EQ(u.detection_track_ids[0], id_a);
  EXPECT_NE(id_a, id_b);
}

TEST(Tracker, FinishEndsTracksAndResetRestartsIds) {
  Runner run;
  for (int i = 0; i < 6; ++i) run.Step({Det({0, 0, 1}, 1, "open", 1), Det({0.5, 0, 1})});
  const std::vector<TrackEvent> end = run.tracker.Finish(6, 6 * kFrameUs);
  ASSERT_EQ(end.size(), 3u);
  EXPECT_EQ(end[0].type, "gesture_end");
  EXPECT_EQ(end[1].type, "track_end");
  EXPECT_EQ(end[2].type, "track_end");
  EXPECT_EQ(run.tracker.live_tracks(), 0);
  for (int i = 0; i < 3; ++i) run.Step({Det({0, 0, 1})});
  EXPECT_EQ(run.events.back().track_id, 3);  // ids go on after Finish
  run.tracker.Reset();
  EXPECT_EQ(run.tracker.live_tracks(), 0);
  TrackerUpdate u;
  for (int i = 0; i < 3; ++i) u = run.Step({Det({0, 0, 1})});
  EXPECT_EQ(u.detection_track_ids[0], 1);
}

TEST(Tracker, DetectionFromHand) {
  HandObservation h;
  h.person_id = 2;
  h.metric = true;
  h.palm_center_m = {0.1, 0.2, 1.3};
  h.palm_center_px = {100, 120};
  h.gesture = "fist";
  h.gesture_confidence = 0.7;
  h.finger_count = 0;
  TrackerDetection d = DetectionFromHand(h);
  EXPECT_EQ(d.position_m, h.palm_center_m);
  EXPECT_EQ(d.position_px, h.palm_center_px);
  EXPECT_EQ(d.person_id, 2);
  EXPECT_EQ(d.gesture, "fist");
  EXPECT_FALSE(d.pointing);
  h.metric = false;
  d = DetectionFromHand(h);
  EXPECT_TRUE(std::isnan(d.position_m.x));
}

TEST(Tracker, BoundedStateOver20000FramesOfBirthsAndDeaths) {
  cv::RNG rng(2024);
  TrackerParams params;
  params.max_tracks = 24;
  HandTracker tracker(params);
  struct Live {
    cv::Point3d p, v;
    int until;
  };
  std::vector<Live> live;
  int max_live = 0, max_live_late = 0, max_events = 0, last_id = 0;
  for (int f = 0; f < 20000; ++f) {
    if (live.size() < 6 && rng.uniform(0.0, 1.0) < 0.05) {
      live.push_back({{rng.uniform(-1.0, 1.0), rng.uniform(-0.6, 0.6), rng.uniform(0.8, 3.0)},
                      {rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3)},
                      f + rng.uniform(1, 300)});
    }
    std::erase_if(live, [&](const Live& l) { return l.until <= f; });
    std::vector<TrackerDetection> dets;
    for (Live& l : live) {
      l.p += l.v * (kFrameUs * 1e-6);
      if (rng.uniform(0.0, 1.0) < 0.9) dets.push_back(Det(l.p, 1, rng.uniform(0, 2) ? "open" : "fist", 0.8));
    }
    if (rng.uniform(0.0, 1.0) < 0.2) dets.push_back(Det({rng.uniform(-2.0, 2.0), rng.uniform(-1.0, 1.0), 2.5}));
    const TrackerUpdate u = tracker.Update(f, f * kFrameUs, dets);
    ASSERT_LE(int(u.tracks.size()), params.max_tracks);
    max_live = std::max(max_live, tracker.live_tracks());
    if (f >= 10000) max_live_late = std::max(max_live_late, tracker.live_tracks());
    max_events = std::max(max_events, int(u.events.size()));
    for (const TrackEvent& e : u.events) last_id = std::max(last_id, e.track_id);
  }
  EXPECT_LE(max_live, 6 + 1 + 6 * 2);  // live hands, clutter, and recently lost tracks coasting
  EXPECT_LE(max_live_late, max_live);
  EXPECT_LT(max_events, 40);
  EXPECT_GT(last_id, 100);  // many births and deaths really happened
  for (int i = 0; i <= params.max_coast_frames; ++i) tracker.Update(20000 + i, (20000 + i) * kFrameUs, {});
  EXPECT_EQ(tracker.live_tracks(), 0);
}

TEST(Tracker, MaxTracksCapsBirths) {
  Runner run(TrackerParams{.max_tracks = 3});
  std::vector<TrackerDetection> dets;
  for (int i = 0; i < 6; ++i) dets.push_back(Det({i * 0.5, 0, 2}));
  TrackerUpdate u;
  for (int i = 0; i < 4; ++i) u = run.Step(dets);
  EXPECT_EQ(u.tracks.size(), 3u);
  EXPECT_EQ(std::count(u.detection_track_ids.begin(), u.detection_track_ids.end(), 0), 3);
}

TEST(Tracker, InvalidParamsThrowNamingTheField) {
  auto message = [](const TrackerParams& p) {
    try {
      HandTracker t(p);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_THAT(message(TrackerParams{.max_coast_frames = 10}), HasSubstr("max_coast_frames"));
  EXPECT_THAT(message(TrackerParams{.gate_m = -1}), HasSubstr("gate_m"));
  EXPECT_THAT(message(TrackerParams{.confirm_hits = 0}), HasSubstr("confirm_hits"));
  EXPECT_THAT(message(TrackerParams{.process_noise_accel = 0}), HasSubstr("process_noise_accel"));
  EXPECT_THAT(message(TrackerParams{.measurement_noise_m = kNaN}), HasSubstr("measurement_noise_m"));
  EXPECT_THAT(message(TrackerParams{.nominal_dt_s = 0}), HasSubstr("nominal_dt_s"));
  EXPECT_THAT(message(TrackerParams{.gesture_window = 0}), HasSubstr("gesture_window"));
  EXPECT_THAT(message(TrackerParams{.gesture_min_frames = 0}), HasSubstr("gesture_min_frames"));
  EXPECT_THAT(message(TrackerParams{.point_at_min_frames = 0}), HasSubstr("point_at_min_frames"));
  const std::string both = message(TrackerParams{.gate_m = 0.3, .max_gate_m = 0.2, .max_tracks = 0});
  EXPECT_THAT(both, HasSubstr("max_gate_m"));
  EXPECT_THAT(both, HasSubstr("max_tracks"));
  EXPECT_THAT(both, HasSubstr("HandTracker"));
  EXPECT_TRUE(TrackerParams{}.Validate().empty());
  EXPECT_THROW(TrackingEvaluator e(TrackingEvalParams{.gate_m = 0}), InvalidArgument);
  EXPECT_THROW(TrackingEvaluator e(TrackingEvalParams{.dropout_min_frames = 0}), InvalidArgument);
}

TEST(TrackingAssignment, MatchesBruteForce) {
  // Random matrices up to 6 x 6 with forbidden pairs: the most allowed pairs, then the least cost.
  cv::RNG rng(11);
  const double forbidden = 1e30;
  for (int trial = 0; trial < 500; ++trial) {
    const int rows = rng.uniform(1, 7), cols = rng.uniform(1, 7);
    std::vector<double> cost(size_t(rows * cols));
    for (double& c : cost) c = rng.uniform(0.0, 1.0) < 0.35 ? forbidden : rng.uniform(0.0, 0.3);
    const std::vector<int> got = internal::SolveAssignment(cost, rows, cols, forbidden);
    ASSERT_EQ(int(got.size()), rows);
    int got_n = 0;
    double got_cost = 0;
    std::vector<char> col_used(size_t(cols), 0);
    for (int r = 0; r < rows; ++r) {
      if (got[size_t(r)] < 0) continue;
      ASSERT_LT(got[size_t(r)], cols);
      ASSERT_FALSE(col_used[size_t(got[size_t(r)])]);
      col_used[size_t(got[size_t(r)])] = 1;
      const double c = cost[size_t(r * cols + got[size_t(r)])];
      ASSERT_LT(c, forbidden);
      ++got_n;
      got_cost += c;
    }
    // Brute force: each row takes a free column or none.
    int best_n = -1;
    double best_cost = 0;
    std::vector<int> pick(size_t(rows), -1);
    std::function<void(int, int, double)> search = [&](int r, int n, double sum) {
      if (r == rows) {
        if (n > best_n || (n == best_n && sum < best_cost)) best_n = n, best_cost = sum;
        return;
      }
      search(r + 1, n, sum);
      for (int c = 0; c < cols; ++c) {
        const double v = cost[size_t(r * cols + c)];
        if (v >= forbidden || std::find(pick.begin(), pick.end(), c) != pick.end()) continue;
        pick[size_t(r)] = c;
        search(r + 1, n + 1, sum + v);
        pick[size_t(r)] = -1;
      }
    };
    search(0, 0, 0);
    EXPECT_EQ(got_n, best_n) << "trial " << trial;
    EXPECT_NEAR(got_cost, best_cost, 1e-9) << "trial " << trial;
  }
}

// ---- evaluation ------------------------------------------------------------------------------

TEST(TrackingEval, CountsAnInducedIdSwitch) {
  // Two hands that swap places from one frame to the next: the tracker follows the positions, so
  // both truth hands change track id while both tracks live on: two id switches.
  Runner run;
  TrackingEvaluator eval;
  const cv::Point3d a(-0.2, 0, 1.5), b(0.2, 0, 1.5);
  for (int f = 0; f < 40; ++f) {
    const bool swapped = f >= 20;
    const std::vector<TruthHandPosition> truth = {{1, swapped ? b : a, true}, {2, swapped ? a : b, true}};
    const TrackerUpdate u = run.Step({Det(truth[0].position_m), Det(truth[1].position_m)});
    eval.Add({f, truth, ReportedTracks(u)});
  }
  const TrackingEvalSummary s = eval.Summary();
  EXPECT_EQ(s.id_switches, 2);
  EXPECT_EQ(s.id_changes_after_loss, 0);
  EXPECT_EQ(s.false_tracks, 0);
  EXPECT_EQ(s.truth_hand_frames, 80);
  EXPECT_EQ(s.matched, 76);
  EXPECT_EQ(s.misses, 4);
  EXPECT_NEAR(s.mota, 1.0 - (4.0 + 2.0) / 80.0, 1e-12);
  EXPECT_EQ(s.distinct_truth_hands, 2);
  EXPECT_EQ(s.distinct_track_ids, 2);
}

TEST(TrackingEval, SwitchesLossesFragmentsAndDropouts) {
  std::vector<TrackingEvalFrame> frames;
  const cv::Point3d p(0, 0, 1), far(1, 0, 1);
  int f = 0;
  auto add = [&](std::vector<TruthHandPosition> truth, std::vector<TrackPosition> tracks) {
    frames.push_back({f++, std::move(truth), std::move(tracks)});
  };
  for (int i = 0; i < 5; ++i) add({{1, p, true}}, {{5, p}});
  add({{1, p, true}}, {{6, p}, {5, far}});  // id 5 still alive elsewhere: a switch, and a false track
  add({{1, p, true}}, {{6, p}});
  add({{1, p, true}}, {});                  // missed
  add({{1, p, true}}, {{7, p}});            // 6 is gone: a change after loss, and a fragmentation
  for (int i = 0; i < 10; ++i) add({{1, p, false}}, {{7, p}});  // dropout, coasting track: not false
  add({{1, p, true}}, {{7, p}});            // recovered
  for (int i = 0; i < 12; ++i) add({}, {});  // the hand is absent: a dropout too
  add({{1, p, true}}, {{8, p}});            // not recovered
  const TrackingEvalSummary s = EvaluateTracking(frames, {.gate_m = 0.1, .dropout_min_frames = 10});
  EXPECT_EQ(s.frames, int(frames.size()));
  EXPECT_EQ(s.truth_hand_frames, 11);
  EXPECT_EQ(s.matched, 10);
  EXPECT_EQ(s.misses, 1);
  EXPECT_EQ(s.false_tracks, 1);
  EXPECT_EQ(s.id_switches, 1);
  EXPECT_EQ(s.id_changes_after_loss, 2);
  EXPECT_EQ(s.fragmentations, 1);
  EXPECT_EQ(s.dropouts, 2);
  EXPECT_EQ(s.recovered, 1);
  EXPECT_EQ(s.distinct_track_ids, 4);
  EXPECT_NEAR(s.mota, 1.0 - 3.0 / 11.0, 1e-12);
  const std::string table = ToTable(s);
  EXPECT_THAT(table, HasSubstr("id_switches"));
  EXPECT_THAT(table, HasSubstr("mota"));
}

TEST(TrackingEval, KeepsThePreviousMatchWithinTheGate) {
  // Track 9 is nearer but track 5 is within the gate and was the match: no switch (CLEAR MOT).
  std::vector<TrackingEvalFrame> frames;
  frames.push_back({0, {{1, {0, 0, 1}, true}}, {{5, {0, 0, 1}}}});
  frames.push_back({1, {{1, {0, 0, 1}, true}}, {{9, {0.01, 0, 1}}, {5, {0.08, 0, 1}}}});
  const TrackingEvalSummary s = EvaluateTracking(frames, {.gate_m = 0.1});
  EXPECT_EQ(s.id_switches, 0);
  EXPECT_EQ(s.false_tracks, 1);
}

TEST(TrackingEval, RejectsDuplicatedTruthIds) {
  TrackingEvaluator eval;
  EXPECT_THROW(eval.Add({0, {{1, {0, 0, 1}, true}, {1, {1, 0, 1}, true}}, {}}), InvalidArgument);
}

TEST(TrackingEval, TruthHandsAndMarkObserved) {
  FrameGroundTruth gt;
  HandGroundTruth h;
  h.id = 3;
  h.palm_center_m = {0.1, 0.2, 1.0};
  h.mask_area_px = 50;
  gt.hands.push_back(h);
  h.id = 4;
  h.mask_area_px = 0;  // out of view
  gt.hands.push_back(h);
  std::vector<TruthHandPosition> t = TruthHands(gt);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_EQ(t[0].id, 3);
  EXPECT_EQ(t[0].position_m, cv::Point3d(0.1, 0.2, 1.0));
  EXPECT_FALSE(MarkObserved(t, {}, 0.05)[0].observed);
  EXPECT_TRUE(MarkObserved(t, {Det({0.11, 0.2, 1.0})}, 0.05)[0].observed);
  EXPECT_FALSE(MarkObserved(t, {Det({kNaN, 0.2, 1.0})}, 0.05)[0].observed);
}

// ---- JSON ------------------------------------------------------------------------------------

TEST(TrackingJson, EventsAndStates) {
  TrackEvent e;
  e.type = "point_at";
  e.track_id = 2;
  e.frame = 17;
  e.timestamp_us = 566661;
  e.position_m = {0.1, 0.2, 1.3};
  e.gesture = "point";
  e.target_m = cv::Point3d(0.5, kNaN, 2);
  e.region_id = 4;
  e.target = "surface";
  const nlohmann::ordered_json j = TrackEventToJson(e);
  EXPECT_EQ(j["type"], "point_at");
  EXPECT_EQ(j["track_id"], 2);
  EXPECT_EQ(j["frame"], 17);
  EXPECT_EQ(j["timestamp_us"], 566661);
  EXPECT_EQ(j["target"], "surface");
  EXPECT_EQ(j["region_id"], 4);
  EXPECT_TRUE(j["target_m"][1].is_null());
  EXPECT_DOUBLE_EQ(j["target_m"][0].get<double>(), 0.5);
  EXPECT_EQ(TrackEventToJsonLine(e).find('\n'), std::string::npos);

  TrackEvent start;
  start.type = "track_start";
  EXPECT_FALSE(TrackEventToJson(start).contains("gesture"));
  EXPECT_FALSE(TrackEventToJson(start).contains("target_m"));

  Runner run;
  TrackerUpdate u;
  for (int i = 0; i < 3; ++i) u = run.Step({Det({0, 0, 1}, 1, "open", 1), Det({kNaN, 0, 1})});
  u = run.Step({Det({0, 0, 1}, 1, "open", 1), Det({1, 0, 1})});  // plus a tentative track
  const nlohmann::ordered_json line = nlohmann::ordered_json::parse(TrackerUpdateToJsonLine(u));
  EXPECT_EQ(line["frame"], 3);
  EXPECT_EQ(line["detection_track_ids"], nlohmann::ordered_json::array({1, 0}));
  ASSERT_EQ(line["tracks"].size(), 1u);
  const auto& t = line["tracks"][0];
  for (const char* key : {"id", "confirmed", "coasting", "position_m", "velocity_mps", "position_sigma_m",
                          "position_px", "hits", "missed", "age", "person_id", "gesture", "gesture_confidence",
                          "finger_count", "detection_index"}) {
    EXPECT_TRUE(t.contains(key)) << key;
  }
  EXPECT_EQ(t["gesture"], "open");
  EXPECT_EQ(TrackerUpdateToJson(u, false)["tracks"].size(), 2u);
}

}  // namespace
}  // namespace rgbdhand
