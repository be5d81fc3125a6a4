#pragma once

/// \file skeleton.h
/// Upper-body skeletons from depth (issue 11; docs/skeleton.md), the surveillance thesis's method
/// done with open tools:
///   - each person of the segmentation (a grown depth layer) is cleaned by opening (erosion, then
///     dilation) with its small blobs removed;
///   - an upper-body detector (OpenCV's Haar upper-body cascade, loaded by skeleton_io.h) on a
///     rendering of the person's depth confirms the person and places head and shoulders;
///   - the distance transform DT of the person mask and the thesis's extended distance transform
///     EDT(p, mu) = DT(p) (1 + |I_d(p) - I_d(mu)| / I_d(mu)) (mu the torso centre), which keeps
///     limbs whose image projection is short (an arm reaching towards the camera), give the joints;
///   - each hand of the segmentation is tied to a person and a side (the arm that reaches it), and the
///     elbow-to-hand direction is offered as a second pointing cue.
///
///   SkeletonEstimator estimator(params, LoadHaarUpperBodyDetector());   // detector optional
///   SegmentationResult seg = segmenter.Segment(frame);
///   SkeletonResult sk = estimator.Estimate(frame, seg);
///   for (const Skeleton& s : sk.skeletons) s.joints[static_cast<int>(BodyJoint::kHead)].m ...

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/body_joint.h"
#include "rgbdhand/frame.h"
#include "rgbdhand/hand.h"
#include "rgbdhand/hand_model.h"
#include "rgbdhand/segmentation.h"

namespace rgbdhand {

/// One estimated joint. confidence 0 = not found (px and m NaN).
struct JointEstimate {
  cv::Point2d px{kNaN, kNaN};       ///< Depth-image pixel (continuous, pixel centres at integers).
  cv::Point3d m{kNaN, kNaN, kNaN};  ///< Joint centre in the depth camera frame, metres (metric depth).
  double confidence = 0;            ///< 0..1.
  bool found() const { return confidence > 0; }
};

struct Skeleton {
  int person_id = 0;  ///< The Person::id of the segmentation (frame-local, 1..n).
  std::array<JointEstimate, kBodyJointCount> joints{};  ///< Indexed by BodyJoint.
  bool upper_body_detected = false;  ///< The upper-body detector confirmed this person.
  cv::Rect upper_body_px;            ///< Its detection in the depth image (empty when none).
  std::vector<int> hand_ids;         ///< Frame-local ids of the hands assigned to this person.
  double confidence = 0;             ///< That this layer is a person at all; 0..1.

  const JointEstimate& operator[](BodyJoint j) const { return joints[static_cast<size_t>(j)]; }
  JointEstimate& operator[](BodyJoint j) { return joints[static_cast<size_t>(j)]; }
};

/// A hand of the segmentation tied to a person and an arm.
struct HandAssignment {
  int hand_id = 0;    ///< HandObservation::id.
  int person_id = 0;  ///< Skeleton::person_id; 0 = no person claims it.
  HandSide side = HandSide::kRight;  ///< The person's own side.
  double confidence = 0;             ///< 0..1.
  /// Unit direction from the elbow to the hand (palm centre), metres; NaN when no elbow was found.
  /// The second pointing cue next to the finger ray.
  cv::Vec3d arm_direction{kNaN, kNaN, kNaN};
};

struct SkeletonResult {
  std::vector<Skeleton> skeletons;       ///< One per person kept, in the order of seg.people.
  std::vector<HandAssignment> hands;     ///< One per hand of seg.hands, same order.
};

/// Finds upper bodies in an 8-bit grey image. Implementations need not be thread-safe; the
/// estimator serialises its calls.
class UpperBodyDetector {
 public:
  virtual ~UpperBodyDetector() = default;
  /// \return upper-body boxes (head and shoulders) with sizes in [min_size, max_size].
  virtual std::vector<cv::Rect> Detect(const cv::Mat& grey, cv::Size min_size,
                                       cv::Size max_size) = 0;
};

enum class UpperBodySource {
  kOff,    ///< No detector: joints from the distance transforms and body proportions only.
  kDepth,  ///< The detector runs on a rendering of the person's depth (near = bright).
  kColor,  ///< The detector runs on the colour frame (registered through the calibration).
};
std::string ToString(UpperBodySource source);  ///< off, depth, color
std::optional<UpperBodySource> UpperBodySourceFromString(std::string_view name);

/// Every threshold of the method (docs/skeleton.md says what each does and how it was chosen).
struct SkeletonParams {
  int open_px = 2;               ///< Opening (erosion, then dilation) radius of the person mask; 0..10.
  int min_blob_px = 60;          ///< Blobs of the cleaned mask below this are dropped; >= 0.
  UpperBodySource upper_body = UpperBodySource::kOff;  ///< kOff by default: the Haar cascade does not
                                                      ///< fire on depth renderings (docs/skeleton.md).
  double upper_body_scale_tolerance = 0.35;  ///< Detector sizes within +-this of the size expected at
                                             ///< the person's depth; (0, 1).
  double min_person_height_m = 0.6;  ///< Layers shorter than this get no skeleton; > 0.
  // The method's own parameters (docs/skeleton.md).
  int upper_body_window_px = 40;     ///< The expected upper-body box is scaled to this width before
                                     ///< detection (cost); 24..400.
  double upper_body_width_m = 0.6;   ///< Expected head-and-shoulders box width, metres; (0.1, 2].
  double render_span_m = 1.0;        ///< Depth rendering: 255 at the nearest body depth down to 55
                                     ///< this much behind, metres; (0, 5].
  double render_span_fraction = 0.5; ///< Relative depth: the span as a fraction of the person's median
                                     ///< depth value (relative thresholds scale with it); (0, 5].
  double front_m = 0.10;             ///< Pixels this much nearer than the person's median depth are
                                     ///< arms/hands in front of the body (not head or trunk); (0, 1].
  double front_fraction = 0.05;      ///< Relative depth: as a fraction of the median depth value; (0, 1].
  double back_m = 0.5;               ///< Pixels this much farther than the median are not the body; (0, 3].
  double back_fraction = 0.25;       ///< Relative depth: as a fraction of the median depth value; (0, 3].
  double neck_widen_ratio = 1.8;     ///< The shoulders start where the silhouette is this many times
                                     ///< the neck's width; (1, 10].
  // Body proportions, in head lengths (top of the head to the neck; 0.295 m for a 1.75 m adult).
  double shoulder_drop_ratio = 0.17;        ///< Shoulder joints below the neck; [0, 2].
  double shoulder_half_width_ratio = 0.64;  ///< Shoulder joints beside the body's axis; (0, 3].
  double torso_drop_ratio = 0.85;           ///< Torso centre below the neck (DT search centre); (0, 3].
  double torso_dt_window_ratio = 0.0;       ///< The torso centre moves to the distance transform's maximum
                                            ///< within +-this around the proportional one; 0 = off; [0, 2].
  double upper_extent_m = 1.1;              ///< Metric: only this much below the top of the person is
                                            ///< processed (head to hanging hands); (0, 3].
  double upper_extent_fraction = 0.7;       ///< Relative depth: that part of the person's box; (0, 1].
  double head_recover_m = 0.4;       ///< Unlabelled pixels up to this far above the person's top, at its
                                     ///< depth and connected to it, rejoin it (a head the segmentation
                                     ///< cut off), metres; 0 = off; [0, 1].
  double head_recover_fraction = 0.1;  ///< Relative depth: as a fraction of the person's box height; [0, 1].
  double head_recover_band_m = 0.25; ///< Those pixels lie within this of the person's median depth; (0, 1].
  double head_recover_band_fraction = 0.12;  ///< Relative depth: as a fraction of the median depth value; (0, 1].
  double upper_arm_ratio = 1.02;            ///< Shoulder to elbow; (0, 3].
  double forearm_ratio = 0.88;              ///< Elbow to wrist; (0, 3].
  double hand_drop_ratio = 0.24;            ///< Hanging hand centre below the wrist; [0, 2].
  double arm_radius_ratio = 0.15;           ///< Upper-arm radius (hanging arm from the silhouette edge); [0, 1].
  double min_head_m = 0.15;          ///< Metric: a head length outside [min, max] is not trusted; > 0.
  double max_head_m = 0.45;          ///<   > min_head_m.
  // Joint centres lie behind the visible surface by a body part's half depth, metres; each [0, 0.5].
  double head_half_depth_m = 0.095;
  double neck_half_depth_m = 0.07;
  double shoulder_half_depth_m = 0.06;
  double torso_half_depth_m = 0.12;
  double elbow_half_depth_m = 0.04;
  double wrist_half_depth_m = 0.027;
  double hand_half_depth_m = 0.015;
  int max_arm_points = 300;          ///< Arm pixels used by the two-segment elbow fit at most; 10..100000.
  int elbow_fit_angles = 72;         ///< Elbow positions tried on the two-link circle; 8..3600.
  double free_space_weight_m2 = 0.01;  ///< Elbow fit: cost (in squared metres, like the fit's mean
                                       ///< squared distance) of each of three arm points (elbow, both
                                       ///< segment midpoints) that projects onto background or lies
                                       ///< in front of the observed surface; 0 = off; [0, 1].
  double free_space_slack_m = 0.08;  ///< An arm point this much in front of the observed surface is
                                     ///< in free space (impossible); [0, 1].
  std::vector<std::string> Validate() const;
};

/// The thesis's extended distance transform EDT(p, mu) = DT(p) (1 + |I_d(p) - I_d(mu)| / I_d(mu)).
/// \param dt        CV_32FC1 distance transform (cv::distanceTransform of a mask).
/// \param depth     CV_16UC1 depth of the same size (0 = no reading: EDT = DT there).
/// \param mu_depth  I_d(mu), the depth at the torso centre in the same units; > 0.
/// \return CV_32FC1 of dt's size.
/// \throws InvalidArgument on wrong types, a size mismatch or mu_depth <= 0.
cv::Mat ExtendedDistanceTransform(const cv::Mat& dt, const cv::Mat& depth, double mu_depth);

/// Every field of SkeletonParams with its name, once: f(name, field) for each (the pipeline config's
/// skeleton.params.* keys come from this list). P is SkeletonParams, const or not.
template <class P, class F>
  requires std::is_same_v<std::remove_const_t<P>, SkeletonParams>
void ForEachField(P& p, F&& f) {
  f("open_px", p.open_px);
  f("min_blob_px", p.min_blob_px);
  f("upper_body", p.upper_body);
  f("upper_body_scale_tolerance", p.upper_body_scale_tolerance);
  f("min_person_height_m", p.min_person_height_m);
  f("upper_body_window_px", p.upper_body_window_px);
  f("upper_body_width_m", p.upper_body_width_m);
  f("render_span_m", p.render_span_m);
  f("render_span_fraction", p.render_span_fraction);
  f("front_m", p.front_m);
  f("front_fraction", p.front_fraction);
  f("back_m", p.back_m);
  f("back_fraction", p.back_fraction);
  f("neck_widen_ratio", p.neck_widen_ratio);
  f("shoulder_drop_ratio", p.shoulder_drop_ratio);
  f("shoulder_half_width_ratio", p.shoulder_half_width_ratio);
  f("torso_drop_ratio", p.torso_drop_ratio);
  f("torso_dt_window_ratio", p.torso_dt_window_ratio);
  f("upper_extent_m", p.upper_extent_m);
  f("upper_extent_fraction", p.upper_extent_fraction);
  f("head_recover_m", p.head_recover_m);
  f("head_recover_fraction", p.head_recover_fraction);
  f("head_recover_band_m", p.head_recover_band_m);
  f("head_recover_band_fraction", p.head_recover_band_fraction);
  f("upper_arm_ratio", p.upper_arm_ratio);
  f("forearm_ratio", p.forearm_ratio);
  f("hand_drop_ratio", p.hand_drop_ratio);
  f("arm_radius_ratio", p.arm_radius_ratio);
  f("min_head_m", p.min_head_m);
  f("max_head_m", p.max_head_m);
  f("head_half_depth_m", p.head_half_depth_m);
  f("neck_half_depth_m", p.neck_half_depth_m);
  f("shoulder_half_depth_m", p.shoulder_half_depth_m);
  f("torso_half_depth_m", p.torso_half_depth_m);
  f("elbow_half_depth_m", p.elbow_half_depth_m);
  f("wrist_half_depth_m", p.wrist_half_depth_m);
  f("hand_half_depth_m", p.hand_half_depth_m);
  f("max_arm_points", p.max_arm_points);
  f("elbow_fit_angles", p.elbow_fit_angles);
  f("free_space_weight_m2", p.free_space_weight_m2);
  f("free_space_slack_m", p.free_space_slack_m);
}

/// Immutable after construction; Estimate() is const and thread-safe.
class SkeletonEstimator {
 public:
  /// \param detector  optional; required when params.upper_body != kOff (else InvalidArgument).
  /// \throws InvalidArgument when params.Validate() reports problems.
  explicit SkeletonEstimator(const SkeletonParams& params = {},
                             std::shared_ptr<UpperBodyDetector> detector = nullptr);
  ~SkeletonEstimator();
  SkeletonEstimator(SkeletonEstimator&&) noexcept;
  SkeletonEstimator& operator=(SkeletonEstimator&&) noexcept;

  /// \param frame  the frame `seg` was computed from (metric or relative depth; with relative depth
  ///               the metric fields stay NaN).
  /// \param seg    people (masks), person_labels and hands of HandSegmenter::Segment.
  /// \throws InvalidArgument on a frame/segmentation size mismatch.
  SkeletonResult Estimate(const RgbdFrame& frame, const SegmentationResult& seg) const;
  const SkeletonParams& params() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rgbdhand
