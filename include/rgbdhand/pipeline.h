#pragma once

/// \file pipeline.h  (target rgbdhand::io)
/// The main job (issue 8): every stage from an RGB-D frame to tracked hands, configured by one
/// PipelineConfig (YAML, see pipeline_config.h), returning a FrameResult per frame with per-stage
/// timings.
///
/// Stages, in order, each switchable: hole filling, registration (colour sampled at depth, for skin
/// and pictures), skin detection, segmentation (people and hands), features (contour curve and
/// fingertips), classification (gesture), pointing (ray, plane and surface hits), tracking (ids,
/// smoothed gestures, events).
///
/// Threading: Analyze() is const and thread-safe (frames may be analysed on several threads);
/// Track() is stateful and must see the analysed frames in capture order, one at a time. Process() is
/// Analyze() + Track().

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/depth.h"
#include "rgbdhand/frame.h"
#include "rgbdhand/hand.h"
#include "rgbdhand/hand_features.h"
#include "rgbdhand/objects.h"
#include "rgbdhand/pointing.h"
#include "rgbdhand/segmentation.h"
#include "rgbdhand/skeleton.h"
#include "rgbdhand/skin.h"
#include "rgbdhand/tracking.h"

namespace rgbdhand {

// ---- Configuration ---------------------------------------------------------------------------

struct HoleFillStage {
  bool enabled = false;  ///< Mode-of-5x5 filling over each person's box before segmentation.
  HoleFillParams params;
};

struct RegistrationStage {
  bool enabled = false;  ///< Colour sampled at depth resolution (ColorAtDepth) into FrameResult; the
                         ///< overlay computes it itself when this is off.
  ColorAtDepthParams params;
};

struct SkinStage {
  bool enabled = false;  ///< Skin candidates and fusion (segmentation.fuse); needs colour.
  SkinParams params;     ///< Fixed-rule methods, or histogram / forest with `model`.
  std::string model;     ///< Skin model file (train skin) for histogram / forest.
};

struct FeatureStage {
  bool enabled = true;   ///< Contour curve and fingertips.
  CurveParams curve;
  FingerParams fingers;
};

struct ClassificationStage {
  bool enabled = true;
  /// Gesture model file (train gestures). Empty: the finger-count rule (0 fingers closed, 1 point
  /// when it is the only one, 2 two, 3+ open), which needs no training.
  std::string model;
  double min_confidence = 0.0;  ///< Below this the gesture is "unknown"; 0..1.
};

enum class PlaneMode { kNone, kFit, kGiven };
std::string ToString(PlaneMode mode);  ///< none, fit, given
std::optional<PlaneMode> PlaneModeFromString(std::string_view name);

struct PointingStage {
  bool enabled = true;
  /// Which hands get a ray: those whose gesture (smoothed by the tracker when tracking is on) is one
  /// of these (comma list), and any hand showing exactly one finger when `one_finger` is set.
  std::string gestures = "point";
  bool one_finger = true;
  /// Rays are estimated (Analyze) for hands with 1..this many fingers or a pointing frame gesture, so a
  /// pointing track keeps its ray through a frame where the thumb shows too; Track() keeps the rays
  /// of the hands the rule above selects. 1..5.
  int max_candidate_fingers = 2;
  PointingParams params;
  PlaneMode plane = PlaneMode::kFit;  ///< Hit point on a plane: fitted per frame (RANSAC) or given.
  cv::Vec4d given_plane{0, -1, 0, 1};  ///< kGiven: n . x = d as (nx, ny, nz, d), metres.
  PlaneFitParams plane_fit;
  bool march = true;     ///< Hit point on the depth surface (ray marching) with its region id.
  RayMarchParams ray;
  double region_step_m = 0.02;  ///< LabelDepthRegions step for the hit's region id; > 0.
};

/// Objects held in the hand (issue 9; docs/objects.md): the region next to each hand, its centre and
/// distance, and its category when a model is given.
struct ObjectStage {
  bool enabled = false;
  /// Object model file (train objects). Empty: objects are segmented and measured but not named
  /// (category empty).
  std::string model;
  ObjectSegmentParams segment;  ///< Used when there is no model (a model brings its own).
  double min_confidence = 0.0;  ///< Below this the category is "unknown"; 0..1.
};
/// Upper-body skeletons from depth (issue 11; docs/skeleton.md): joints per person, each hand tied to
/// a person, a side and an arm (the elbow-to-hand direction, a second pointing cue).
struct SkeletonStage {
  bool enabled = false;
  SkeletonParams params;
  /// Haar upper-body cascade for params.upper_body = depth or color (Debian's opencv-data).
  std::string cascade = "/usr/share/opencv4/haarcascades/haarcascade_upperbody.xml";
};

/// Tracker defaults for whole people (their centre moves less per frame than a hand but is measured
/// more coarsely): a wider gate, a larger measurement noise, confirmed on the first frame.
TrackerParams PeopleTrackerParams();

struct TrackingStage {
  bool enabled = true;
  TrackerParams params;
  /// Also follow people (the same Kalman tracker on each person's centre: the skeleton's torso joint,
  /// else the box centre at the median depth): stable person ids, person_start / person_end events.
  bool people = true;
  TrackerParams people_params = PeopleTrackerParams();
};

struct PipelineConfig {
  HoleFillStage hole_filling;
  RegistrationStage registration;
  SkinStage skin;
  SegmentationParams segmentation;
  FeatureStage features;
  ClassificationStage classification;
  PointingStage pointing;
  ObjectStage objects;
  SkeletonStage skeleton;
  TrackingStage tracking;
  std::vector<std::string> Validate() const;
};

// ---- Results ---------------------------------------------------------------------------------

struct PointingResult {
  PointingEstimate ray;                     ///< found == true.
  std::optional<cv::Point3d> plane_hit_m;   ///< Where the ray meets the plane.
  std::optional<SurfaceHit> surface_hit;    ///< Where the ray meets the depth surface.
};

struct HandResult {
  HandObservation hand;                  ///< hand.id: the frame-local label (1..n).
  int track_id = 0;                      ///< Stable id over frames; 0 = not (yet) tracked.
  std::string frame_gesture;             ///< This frame's gesture before smoothing.
  double frame_gesture_confidence = 0;
  std::optional<PointingResult> pointing;
  /// Skeleton stage on: the person, side and arm this hand was tied to (hand.person_id follows it).
  std::optional<HandAssignment> arm;
};

struct ObjectResult {
  DetectedObject object;  ///< object.hand_id: the frame-local id of the hand holding it.
  int hand_track_id = 0;  ///< The holding hand's track id; 0 = not tracked.
};
struct PersonSummary {
  int id = 0;                    ///< Frame-local (Person::id, 1..n).
  int track_id = 0;              ///< Stable over frames (tracking.people); 0 = not tracked.
  cv::Point3d position_m{kNaN, kNaN, kNaN};  ///< The centre the people tracker follows (metric).
  cv::Rect bbox_px;
  double distance_m = kNaN;      ///< Median depth of the person.
  std::vector<int> hand_ids;     ///< Track ids (frame-local ids when tracking is off).
  std::optional<Skeleton> skeleton;  ///< Skeleton stage on and a skeleton found.
};

/// Milliseconds per stage for one frame (0 for stages switched off).
struct StageTimings {
  double hole_filling = 0, registration = 0, skin = 0, people = 0, hands = 0, features = 0,
         classification = 0, pointing = 0, objects = 0, skeleton = 0, tracking = 0, total = 0;
};

struct FrameResult {
  int frame = 0;
  int64_t timestamp_us = 0;
  std::vector<PersonSummary> people;
  std::vector<HandResult> hands;
  std::vector<ObjectResult> objects;  ///< Objects stage on: at most one per hand.
  bool tracked = false;              ///< The tracking stage ran (HandResult::track_id is meaningful).
  std::vector<TrackState> tracks;    ///< Every live track (including coasting ones).
  std::vector<TrackEvent> events;
  std::optional<Plane> plane;        ///< The plane used for pointing hits.
  std::vector<std::string> warnings; ///< Timestamp problems and the like, one line each.
  StageTimings timing_ms;
  cv::Mat registered_color;          ///< Registration stage on: CV_8UC3 at depth size.
  cv::Mat person_labels;             ///< CV_8UC1 at depth size (person id), for pictures.
};

/// Every stage, configured once. Construction loads the model files the config names.
class Pipeline {
 public:
  /// \throws InvalidArgument (invalid config), IoError (a model file cannot be read).
  explicit Pipeline(PipelineConfig config);
  ~Pipeline();
  Pipeline(Pipeline&&) noexcept;
  Pipeline& operator=(Pipeline&&) noexcept;

  /// The per-frame stages before tracking. Thread-safe. \throws InvalidArgument for a frame that
  /// breaks the contract (wrong type, size differing from its calibration).
  FrameResult Analyze(const RgbdFrame& frame) const;
  /// Tracking, in capture order: track ids, smoothed gestures, events, timestamp checks.
  void Track(FrameResult& result);
  FrameResult Process(const RgbdFrame& frame);
  /// The end of the stream: ends every track (gesture_end, track_end events, tagged `last_frame`).
  std::vector<TrackEvent> Finish(int last_frame, int64_t timestamp_us);

  /// Forgets the tracks (a new recording).
  void Reset();
  const PipelineConfig& config() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbdhand
