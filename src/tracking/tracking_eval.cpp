// Tracking evaluation (tracking_eval.h): CLEAR-MOT style counts per frame.

#include "rgbdhand/tracking_eval.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "rgbdhand/error.h"
#include "tracking/assignment.h"

namespace rgbdhand {

std::vector<std::string> TrackingEvalParams::Validate() const {
  std::vector<std::string> e;
  if (!(gate_m > 0 && gate_m <= 10)) e.push_back("gate_m must be in (0, 10] (got " + std::to_string(gate_m) + ")");
  if (dropout_min_frames < 1) {
    e.push_back("dropout_min_frames must be >= 1 (got " + std::to_string(dropout_min_frames) + ")");
  }
  return e;
}

TrackingEvaluator::TrackingEvaluator(TrackingEvalParams params) : params_(params) {
  ThrowIfInvalid(params_.Validate(), "TrackingEvaluator: invalid TrackingEvalParams");
}

void TrackingEvaluator::Add(const TrackingEvalFrame& frame) {
  const std::vector<TruthHandPosition>& truth = frame.truth;
  const std::vector<TrackPosition>& tracks = frame.tracks;
  std::set<int> ids;
  for (const TruthHandPosition& h : truth) {
    if (!ids.insert(h.id).second) {
      throw InvalidArgument("TrackingEvaluator::Add: truth hand id " + std::to_string(h.id) +
                            " appears twice in frame " + std::to_string(frame.frame));
    }
  }
  ++sum_.frames;
  for (const TrackPosition& t : tracks) track_ids_.emplace(t.track_id, 1);

  // Matching: a hand keeps its previous track while that track is within the gate; the rest by
  // the Hungarian method on distance.
  const size_t nt = truth.size(), nk = tracks.size();
  std::vector<int> match(nt, -1);
  std::vector<char> taken(nk, 0);
  for (size_t i = 0; i < nt; ++i) {
    const auto it = hands_.find(truth[i].id);
    if (it == hands_.end() || it->second.last_matched_id == 0) continue;
    for (size_t k = 0; k < nk; ++k) {
      if (taken[k] || tracks[k].track_id != it->second.last_matched_id) continue;
      if (cv::norm(tracks[k].position_m - truth[i].position_m) <= params_.gate_m) {
        match[i] = int(k);
        taken[k] = 1;
      }
      break;
    }
  }
  std::vector<int> rows, cols;
  for (size_t i = 0; i < nt; ++i) {
    if (match[i] < 0) rows.push_back(int(i));
  }
  for (size_t k = 0; k < nk; ++k) {
    if (!taken[k]) cols.push_back(int(k));
  }
  const double forbidden = 1e30;
  std::vector<double> cost(rows.size() * cols.size(), forbidden);
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t c = 0; c < cols.size(); ++c) {
      const double d = cv::norm(tracks[size_t(cols[c])].position_m - truth[size_t(rows[r])].position_m);
      if (d <= params_.gate_m) cost[r * cols.size() + c] = d;
    }
  }
  const std::vector<int> m = internal::SolveAssignment(cost, int(rows.size()), int(cols.size()), forbidden);
  for (size_t r = 0; r < rows.size(); ++r) {
    if (m[r] < 0) continue;
    match[size_t(rows[r])] = cols[size_t(m[r])];
    taken[size_t(cols[size_t(m[r])])] = 1;
  }
  for (size_t k = 0; k < nk; ++k) {
    if (!taken[k]) ++sum_.false_tracks;
  }

  auto alive = [&](int id) {
    return std::any_of(tracks.begin(), tracks.end(), [&](const TrackPosition& t) { return t.track_id == id; });
  };

  // Hands absent from this frame count as unobserved.
  for (auto& [id, rec] : hands_) {
    if (!ids.count(id)) {
      ++rec.unobserved_run;
      rec.longest_gap = std::max(rec.longest_gap, rec.unobserved_run);
    }
  }

  for (size_t i = 0; i < nt; ++i) {
    const TruthHandPosition& h = truth[i];
    HandRecord& rec = hands_[h.id];
    const int k = match[i];
    if (!h.observed) {
      ++rec.unobserved_run;
      rec.longest_gap = std::max(rec.longest_gap, rec.unobserved_run);
      if (k >= 0) rec.last_matched_id = tracks[size_t(k)].track_id;
      continue;
    }
    rec.unobserved_run = 0;
    ++sum_.truth_hand_frames;
    if (k < 0) {
      if (rec.last_id != 0) rec.unmatched_since = true;
      continue;
    }
    const int id = tracks[size_t(k)].track_id;
    ++sum_.matched;
    distance_sum_m_ += cv::norm(tracks[size_t(k)].position_m - h.position_m);
    if (rec.last_id != 0) {
      if (id != rec.last_id) {
        if (alive(rec.last_id)) {
          ++sum_.id_switches;
        } else {
          ++sum_.id_changes_after_loss;
        }
      }
      if (rec.unmatched_since) ++sum_.fragmentations;
      if (rec.longest_gap >= params_.dropout_min_frames) {
        ++sum_.dropouts;
        if (id == rec.last_id) ++sum_.recovered;
      }
    }
    rec.last_id = id;
    rec.last_matched_id = id;
    rec.unmatched_since = false;
    rec.longest_gap = 0;
  }
}

TrackingEvalSummary TrackingEvaluator::Summary() const {
  TrackingEvalSummary s = sum_;
  s.misses = s.truth_hand_frames - s.matched;
  s.mota = s.truth_hand_frames > 0
               ? 1.0 - double(s.misses + s.false_tracks + s.id_switches) / double(s.truth_hand_frames)
               : 0.0;
  s.motp_m = s.matched > 0 ? distance_sum_m_ / s.matched : 0.0;
  s.distinct_truth_hands = int(hands_.size());
  s.distinct_track_ids = int(track_ids_.size());
  return s;
}

TrackingEvalSummary EvaluateTracking(const std::vector<TrackingEvalFrame>& frames, const TrackingEvalParams& params) {
  TrackingEvaluator evaluator(params);
  for (const TrackingEvalFrame& f : frames) evaluator.Add(f);
  return evaluator.Summary();
}

std::vector<TrackPosition> ReportedTracks(const TrackerUpdate& update) {
  std::vector<TrackPosition> out;
  for (const TrackState& t : update.tracks) {
    if (t.confirmed) out.push_back({t.id, t.position_m});
  }
  return out;
}

std::vector<TruthHandPosition> TruthHands(const FrameGroundTruth& truth, int min_area_px) {
  std::vector<TruthHandPosition> out;
  for (const HandGroundTruth& h : truth.hands) {
    if (h.mask_area_px < min_area_px) continue;
    out.push_back({h.id, cv::Point3d(h.palm_center_m[0], h.palm_center_m[1], h.palm_center_m[2]), true});
  }
  return out;
}

std::vector<TruthHandPosition> MarkObserved(std::vector<TruthHandPosition> truth,
                                            const std::vector<TrackerDetection>& detections, double gate_m) {
  for (TruthHandPosition& h : truth) {
    h.observed = std::any_of(detections.begin(), detections.end(), [&](const TrackerDetection& d) {
      return cv::norm(d.position_m - h.position_m) <= gate_m;  // false for NaN
    });
  }
  return truth;
}

std::string ToTable(const TrackingEvalSummary& s) {
  std::string out;
  char line[96];
  auto row_i = [&](const char* name, int v) {
    std::snprintf(line, sizeof line, "%-24s %10d\n", name, v);
    out += line;
  };
  auto row_d = [&](const char* name, double v, int decimals) {
    std::snprintf(line, sizeof line, "%-24s %10.*f\n", name, decimals, v);
    out += line;
  };
  row_i("frames", s.frames);
  row_i("truth_hand_frames", s.truth_hand_frames);
  row_i("matched", s.matched);
  row_i("misses", s.misses);
  row_i("false_tracks", s.false_tracks);
  row_i("id_switches", s.id_switches);
  row_i("id_changes_after_loss", s.id_changes_after_loss);
  row_i("fragmentations", s.fragmentations);
  row_i("dropouts", s.dropouts);
  row_i("recovered", s.recovered);
  row_i("distinct_truth_hands", s.distinct_truth_hands);
  row_i("distinct_track_ids", s.distinct_track_ids);
  row_d("mota", s.mota, 4);
  row_d("motp_m", s.motp_m, 4);
  return out;
}

}  // namespace rgbdhand
