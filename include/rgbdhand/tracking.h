#pragma once

/// \file tracking.h
/// Hands followed over time (issue 8; docs/tracking.md): one constant-velocity Kalman filter per
/// hand (cv::KalmanFilter, state x y z vx vy vz in the depth camera frame), detections assigned to
/// tracks by a globally optimal (Hungarian) match on 3D distance within a gate, stable ids, births
/// and deaths with hysteresis, coasting through dropped or hand-less frames, the gesture smoothed
/// over a window, and events (track_start, track_end, gesture_start, gesture_end, point_at).
///
/// The tracker is the toolkit's one stateful piece besides the hand-state filter. Its memory is
/// bounded: at most `max_tracks` tracks, each holding a fixed-size gesture window, whatever the
/// length of the stream. It does no I/O; tracking_json.h (target rgbdhand::io) writes its output.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/hand.h"

namespace rgbdhand {

/// What a hand points at this frame (from EstimatePointing plus IntersectRayPlane / MarchRay).
struct PointingTarget {
  cv::Point3d origin_m{0, 0, 0};      ///< Ray origin (the fingertip), metres.
  cv::Vec3d direction{0, 0, 1};       ///< Unit ray direction.
  std::optional<cv::Point3d> hit_m;   ///< Where the ray meets the scene; nullopt = points at nothing.
  int region_id = -1;                 ///< Depth region of the hit (SurfaceHit::region_id); -1 = none.
  std::string target;                 ///< What was hit: "plane", "surface", or "" (nothing).
};

/// One hand of one frame as the tracker sees it.
struct TrackerDetection {
  cv::Point3d position_m{kNaN, kNaN, kNaN};  ///< Palm centre, metres. Non-finite = not tracked.
  cv::Point2d position_px{0, 0};             ///< Palm centre in the depth image (x = col), passed through.
  int person_id = 0;                         ///< Person of the hand this frame; 0 = unknown.
  std::string gesture;                       ///< Classifier label; "" = not classified.
  double gesture_confidence = 0;             ///< 0..1 (clamped); the vote weight of `gesture`.
  int finger_count = 0;
  std::optional<PointingTarget> pointing;    ///< Only when a pointing ray was estimated.
};

/// A detection from a described and recognised hand: palm centre (metres and pixels), person,
/// gesture, confidence and finger count; `pointing` as given.
TrackerDetection DetectionFromHand(const HandObservation& hand, std::optional<PointingTarget> pointing = {});

struct TrackerParams {
  // --- assignment ---
  double gate_m = 0.25;            ///< Largest 3D distance of a detection from a track's predicted
                                   ///< position for a match; (0, 5].
  double gate_sigmas = 2.0;        ///< The gate widens by this many predicted position sigmas (the
                                   ///< filter's uncertainty grows while a track coasts); 0..10.
  double max_gate_m = 0.5;         ///< Cap of the widened gate; >= gate_m.
  double person_mismatch_m = 0.05; ///< Added to the matching cost of a coasting track whose
                                   ///< person_id differs from the detection's (both known), so a
                                   ///< returning hand prefers its own person's track; 0..1.
  // --- births and deaths ---
  int confirm_hits = 3;            ///< A track is confirmed (gets its id, is reported) after this many
                                   ///< matched frames; 1..100.
  int tentative_max_missed = 1;    ///< An unconfirmed track dies after more missed frames than this; 0..100.
  int max_coast_frames = 15;       ///< A confirmed track survives this many frames without a detection,
                                   ///< predicted by its filter; then it ends. 11..1000 (a 10-frame
                                   ///< dropout must be survived).
  int max_tracks = 32;             ///< No births beyond this many live tracks (bounded memory); 1..1000.
  // --- motion model ---
  double process_noise_accel = 3.0;    ///< White-noise acceleration sigma, m/s^2; > 0.
  double measurement_noise_m = 0.01;   ///< Palm-centre measurement sigma per axis, metres; > 0.
  double initial_velocity_sigma_mps = 1.0;  ///< Velocity sigma of a new track, m/s; > 0.
  double nominal_dt_s = 1.0 / 30;  ///< Frame interval used when timestamps do not give one (first
                                   ///< frame, duplicated or decreasing, or a gap > max_dt_s); (0, 1].
  double max_dt_s = 1.0;           ///< Larger timestamp steps are not trusted; > nominal_dt_s.
  // --- gesture smoothing ---
  int gesture_window = 9;          ///< Frames of the confidence-weighted majority vote; 1..100.
  double gesture_min_share = 0.5;  ///< The winner must hold this share of the window's weight, else
                                   ///< the vote is "no gesture"; 0..1.
  int gesture_min_frames = 3;      ///< The vote must agree this many frames in a row before the smoothed
                                   ///< gesture changes (gesture_start / gesture_end); 1..100.
  // --- pointing ---
  int point_at_min_frames = 5;     ///< Frames the pointing hit must stay on one target for a point_at; 1..1000.
  double point_at_radius_m = 0.10; ///< Hits within this of the target's mean hit are the same target; > 0.

  /// One message per invalid field; empty when the params are usable.
  std::vector<std::string> Validate() const;
};

/// One live track after an update.
struct TrackState {
  int id = 0;                      ///< Stable id, 1, 2, ... in confirmation order; 0 = not yet confirmed.
  cv::Point3d position_m{0, 0, 0}; ///< Filtered position (corrected, or predicted while coasting).
  cv::Vec3d velocity_mps{0, 0, 0};
  double position_sigma_m = 0;     ///< RMS of the position standard deviations (filter covariance).
  cv::Point2d position_px{0, 0};   ///< Of the last matched detection.
  bool confirmed = false;
  bool coasting = false;           ///< No detection this frame.
  int hits = 0;                    ///< Matched frames in total.
  int missed = 0;                  ///< Frames since the last match.
  int age = 0;                     ///< Frames since birth.
  int person_id = 0;               ///< Of the last matched detection that knew it.
  std::string gesture;             ///< Smoothed gesture; "" = none.
  double gesture_confidence = 0;   ///< The smoothed gesture's share of the window's weight.
  int finger_count = 0;            ///< Of the last matched detection.
  int detection_index = -1;        ///< Index of this frame's matched detection; -1 when coasting.
};

struct TrackEvent {
  std::string type;                ///< track_start, track_end, gesture_start, gesture_end, point_at.
  int track_id = 0;
  int frame = 0;
  int64_t timestamp_us = 0;
  cv::Point3d position_m{0, 0, 0}; ///< The track's position at the event.
  std::string gesture;             ///< gesture_start / gesture_end: the gesture; point_at: the smoothed gesture.
  std::optional<cv::Point3d> target_m;  ///< point_at: mean hit point of the target.
  int region_id = -1;              ///< point_at: region of the last hit; -1 = none.
  std::string target;              ///< point_at: "plane" or "surface".
};

struct TrackerUpdate {
  int frame = 0;
  int64_t timestamp_us = 0;
  double dt_s = 0;                 ///< Prediction interval used.
  bool dt_nominal = false;         ///< dt_s is nominal: first frame, or the timestamp did not increase
                                   ///< or jumped by more than max_dt_s.
  int frames_elapsed = 1;          ///< Frame-index step counted for coasting (>= 1).
  std::vector<int> detection_track_ids;  ///< Parallel to the detections; 0 = untracked or not yet confirmed.
  std::vector<TrackState> tracks;  ///< Every live track: confirmed first by id, then unconfirmed.
  std::vector<TrackEvent> events;  ///< Of this update, in order.
};

/// Follows hands over frames. Feed every frame (also frames without hands or dropped ones, or
/// skip them: a frame-index gap counts as that many missed frames).
class HandTracker {
 public:
  /// \throws InvalidArgument when `params` is invalid (the message names the fields).
  explicit HandTracker(TrackerParams params = {});
  ~HandTracker();
  HandTracker(HandTracker&&) noexcept;
  HandTracker& operator=(HandTracker&&) noexcept;
  HandTracker(const HandTracker&) = delete;
  HandTracker& operator=(const HandTracker&) = delete;

  /// One frame. Detections with a non-finite position are ignored (track id 0).
  TrackerUpdate Update(int frame_index, int64_t timestamp_us, const std::vector<TrackerDetection>& detections);

  /// Ends every confirmed track (gesture_end, track_end events) and clears the tracker: the end of a stream.
  std::vector<TrackEvent> Finish(int frame_index, int64_t timestamp_us);

  /// Forgets all tracks (no events); ids start again at 1.
  void Reset();

  const TrackerParams& params() const;
  int live_tracks() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbdhand
