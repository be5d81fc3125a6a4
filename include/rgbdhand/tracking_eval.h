#pragma once

/// \file tracking_eval.h
/// Scoring a tracker against ground truth, frame by frame (issue 8; docs/tracking.md), in the
/// CLEAR-MOT manner: one-to-one matches within a gate (a ground-truth hand keeps its previous track
/// while that track is within the gate, the rest by the Hungarian method), misses, false tracks, id
/// switches, fragmentations, recovery after dropouts, MOTA and the mean matched distance (MOTP).
/// The evaluator keeps a few numbers per ground-truth hand, not the history: memory is bounded by
/// the number of distinct hands.

#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/ground_truth.h"
#include "rgbdhand/tracking.h"

namespace rgbdhand {

struct TruthHandPosition {
  int id = 0;                       ///< Stable ground-truth hand id (HandGroundTruth::id).
  cv::Point3d position_m{0, 0, 0};  ///< Palm centre.
  /// The hand could be seen this frame (a detection near it). Unobserved hands still absorb a
  /// coasting track (it is not a false track) but count in no score; a run of unobserved frames is
  /// a dropout.
  bool observed = true;
};

struct TrackPosition {
  int track_id = 0;
  cv::Point3d position_m{0, 0, 0};
};

struct TrackingEvalFrame {
  int frame = 0;
  std::vector<TruthHandPosition> truth;
  std::vector<TrackPosition> tracks;  ///< The tracker's reported (confirmed) tracks.
};

struct TrackingEvalParams {
  double gate_m = 0.15;         ///< Largest truth-to-track distance of a match, metres; > 0.
  int dropout_min_frames = 10;  ///< An unobserved run at least this long is a dropout; >= 1.
  std::vector<std::string> Validate() const;
};

struct TrackingEvalSummary {
  int frames = 0;
  int truth_hand_frames = 0;    ///< Observed ground-truth hands summed over frames.
  int matched = 0;              ///< Of those, matched to a track.
  int misses = 0;               ///< truth_hand_frames - matched.
  int false_tracks = 0;         ///< Track-frames matched to no ground-truth hand (observed or not).
  int id_switches = 0;          ///< A hand's matched id changed while its previous track was still reported.
  int id_changes_after_loss = 0;  ///< A hand's matched id changed after its previous track had ended.
  int fragmentations = 0;       ///< A hand's matching resumed after one or more unmatched observed frames.
  int dropouts = 0;             ///< Runs of >= dropout_min_frames unobserved frames between matched frames.
  int recovered = 0;            ///< Of those, the id after equals the id before.
  double mota = 0;              ///< 1 - (misses + false_tracks + id_switches) / truth_hand_frames (0 without truth).
  double motp_m = 0;            ///< Mean truth-to-track distance of the matches.
  int distinct_truth_hands = 0;
  int distinct_track_ids = 0;
};

/// Accumulates frames; Summary() at any time.
class TrackingEvaluator {
 public:
  /// \throws InvalidArgument when `params` is invalid.
  explicit TrackingEvaluator(TrackingEvalParams params = {});
  /// Frames in increasing order. \throws InvalidArgument on a duplicated truth id within a frame.
  void Add(const TrackingEvalFrame& frame);
  TrackingEvalSummary Summary() const;

 private:
  struct HandRecord {
    int last_id = 0;           ///< Track id of the last observed match; 0 = never matched.
    int last_matched_id = 0;   ///< Track id of the last match (observed or not), for continuity.
    bool unmatched_since = false;  ///< Observed but unmatched since the last match.
    int unobserved_run = 0;
    int longest_gap = 0;       ///< Longest unobserved run since the last observed match.
  };
  TrackingEvalParams params_;
  TrackingEvalSummary sum_;
  double distance_sum_m_ = 0;
  std::map<int, HandRecord> hands_;
  std::map<int, char> track_ids_;  ///< Seen ids (for distinct_track_ids); bounded by the ids the tracker made.
};

/// Scores a whole sequence at once.
TrackingEvalSummary EvaluateTracking(const std::vector<TrackingEvalFrame>& frames, const TrackingEvalParams& params = {});

/// The confirmed tracks of an update.
std::vector<TrackPosition> ReportedTracks(const TrackerUpdate& update);

/// The ground-truth hands of a frame with at least `min_area_px` mask pixels, observed = true.
std::vector<TruthHandPosition> TruthHands(const FrameGroundTruth& truth, int min_area_px = 1);

/// `truth` with `observed` set: some detection (finite position) lies within `gate_m` of the hand.
/// A dropped frame (no detections) leaves every hand unobserved.
std::vector<TruthHandPosition> MarkObserved(std::vector<TruthHandPosition> truth,
                                            const std::vector<TrackerDetection>& detections, double gate_m);

/// A fixed-width text table of the summary (one metric per line).
std::string ToTable(const TrackingEvalSummary& summary);

}  // namespace rgbdhand
