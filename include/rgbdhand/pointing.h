#pragma once

/// \file pointing.h
/// Where a finger points in 3D and what it points at (issue 7; docs/pointing.md).
///
/// Three ways to a pointing ray, reported side by side:
///  - kExtremityCount (the pointing paper): PCA of the hand's 3D points; the axis of the largest
///    eigenvalue lambda; extremities c +- 2 sqrt(lambda) v; the fingertip end is the one with fewer
///    points within w_r sqrt(lambda).
///  - kProjectionHistogram (the pointing paper): the points projected on that axis, a histogram of
///    `histogram_bins` bins; the end at the largest difference between adjacent bins is the tip end.
///  - kFingerLine (ours): the pointing finger on the hand's contour (the fingertip farthest from the
///    palm centre, or the recognised index fingertip), a robust 3D line fit of the finger's own
///    points, directed from the knuckle to the tip; the origin is the tip. With a colour frame
///    (PointingColor) the finger's image line is found again in colour and the ray turned into the
///    plane through the colour camera's centre and that line.
/// Then the ray meets a plane (RANSAC fit or given) and the depth surface (marching along the ray).

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/frame.h"
#include "rgbdhand/hand.h"
#include "rgbdhand/hand_features.h"  // PrincipalAxes, HandPoints

namespace rgbdhand {

enum class PointingMethod { kExtremityCount, kProjectionHistogram, kFingerLine };
std::string ToString(PointingMethod method);  ///< extremity, histogram, finger
std::optional<PointingMethod> PointingMethodFromString(std::string_view name);
std::vector<std::string> PointingMethodNames();

struct PointingParams {
  PointingMethod method = PointingMethod::kFingerLine;
  double extremity_radius_weight = 0.5;  ///< w_r of kExtremityCount (the paper tried 1, 0.5, 0.25,
                                         ///< 0.125); radius = w_r sqrt(lambda); (0, 4].
  int histogram_bins = 4;                ///< kProjectionHistogram bins (the paper's best: 4); 2..64.
  int max_points = 4000;                 ///< extremity, histogram: the hand's points are subsampled to at
                                         ///< most this many (HandPoints); >= 10.
  double finger_length_m = 0.09;         ///< kFingerLine: finger points lie within this of the tip; (0, 0.3].
  double finger_exclusion_palm_radii = 1.0;  ///< kFingerLine: and farther than this many palm radii
                                             ///< from the palm centre (the palm is not the finger); 0..5.
  double finger_halfwidth_palm_radii = 0.6;  ///< kFingerLine: and within this of the tip-to-palm
                                             ///< line in the image (the neighbouring fingers are not); > 0.
  int min_finger_points = 8;             ///< kFingerLine: fewer finger points = no ray, at 1 m or
                                         ///< nearer; farther, scaled by (1 m / z)^2, at least 3; >= 3.
  double finger_radius_m = 0.012;        ///< kFingerLine refit: points within this of the first line; (0, 0.05].
  double finger_fit_length_m = 0.05;     ///< kFingerLine refit: and within this of the tip along it
                                         ///< (the outer phalanges, whose direction the ray takes); (0, 0.2].
  double finger_fit_px = 12;             ///< kFingerLine refit: on near hands the fit length is what this
                                         ///< many pixels cover, between 3.5 cm and finger_fit_length_m;
                                         ///< 0 = always finger_fit_length_m; 0..1000.
  double finger_tip_radius_m = 0.0075;   ///< kFingerLine taper model: the finger's radius at the tip
                                         ///< (0 = no taper correction); [0, 0.03].
  double finger_base_radius_m = 0.010;   ///< and at the fit's inner end, about two phalanges in (the
                                         ///< middle joint of an adult index finger is about 2 cm wide); [0, 0.03].
  double hand_reach_m = 0.15;            ///< kFingerLine: mask pixels whose point lies farther than this
                                         ///< from the palm centre in 3D are not the hand (mixed pixels
                                         ///< the mask's closing and hole filling took in, often metres
                                         ///< behind a far finger); [0.05, 0.5].
  double max_tip_depth_jump_m = 0.05;    ///< A point more than this behind the tip's neighbourhood
                                         ///< median is background, not finger; > 0.
  /// kFingerLine: the final direction from the finger's image line and a robust depth slope along
  /// it (false: the 3D Huber line fit's own direction).
  bool image_constrained = true;
  /// kFingerLine: the image-constrained direction replaces the 3D fit's only when they differ by
  /// more than this (on clean depth the 3D fit is the more exact); degrees, 0..90.
  double image_constrained_min_deg = 15;
  /// kFingerLine, when a colour frame is given (PointingColor): the finger's image line is found
  /// again in colour, across sections of the projected finger, and the ray is turned into the plane
  /// through the colour camera's centre and that line (depth keeps the slope towards the camera).
  bool color_refine = true;
  /// Distance of the finger's and the background's median chromaticity ((g, r) / (b + g + r)) below
  /// which colour cannot tell the finger from what is behind it: no refinement; [0, 1].
  double color_min_contrast = 0.015;
  /// A colour refinement turning the ray by more than this is not taken (a wrong colour line); (0, 90].
  double color_max_turn_deg = 20;
  /// Refine only when the colour camera sees finer than the depth camera by this factor (colour fx
  /// over depth fx: Kinect v2 2.96, its colour at 960x540 1.48, Kinect v1 0.89). Where it does not,
  /// the depth mask's own image line is as good and the colour line only adds its errors; [0, 100].
  double color_min_resolution_ratio = 1.4;

  std::vector<std::string> Validate() const;
};

/// The colour frame for kFingerLine's colour refinement. A finger is two or three depth pixels wide
/// at 2.5 m and most of them have no reading; the colour camera sees it whole and, on a Kinect v2,
/// at 2.9 times the depth camera's resolution. Empty `image`: depth only.
using PointingColor = ColorView;

/// The frame's colour for the refinement: empty (depth only) when the frame has no colour, or colour
/// that is not CV_8UC3 at its calibration's colour size (EstimatePointing would reject it).
PointingColor PointingColorOf(const RgbdFrame& frame);

struct PointingEstimate {
  bool found = false;
  PointingMethod method = PointingMethod::kFingerLine;
  cv::Point3d origin_m{0, 0, 0};  ///< The fingertip end (kExtremityCount, kProjectionHistogram: the
                                  ///< extremity c + 2 sqrt(lambda) v on the tip side).
  cv::Vec3d direction{0, 0, 1};   ///< Unit, from the hand towards where it points.
  cv::Point2d tip_px{0, 0};       ///< origin_m projected into the depth image.
  int points_used = 0;
  bool color_refined = false;     ///< kFingerLine: the direction was refined in the colour frame.
};

/// Estimates a pointing ray for one hand by `params.method`. Nothing found (too few points,
/// relative depth, no finger) is `found = false`, not an error.
/// \param depth CV_16UC1 full depth frame of the hand; \param depth_unit_m > 0 (metric).
/// \param color optional colour frame (kFingerLine: PointingParams::color_refine).
/// \throws InvalidArgument on a wrong depth type or size, a colour image that is not CV_8UC3 at its
/// intrinsics' size, or invalid params.
PointingEstimate EstimatePointing(const HandObservation& hand, const cv::Mat& depth, double depth_unit_m,
                                  const CameraIntrinsics& k, const PointingParams& params = {},
                                  const PointingColor& color = PointingColor{});

/// A plane n . x = d (n unit, metres).
struct Plane {
  cv::Vec3d normal{0, 0, 1};
  double d = 0;
  int inliers = 0;
};

struct PlaneFitParams {
  double inlier_m = 0.015;  ///< Point-to-plane distance of an inlier; (0, 1].
  int iterations = 200;     ///< RANSAC hypotheses; 1..100000.
  int sample_step_px = 4;   ///< Depth pixels sampled on this grid; 1..64.
  uint64_t seed = 1;        ///< RANSAC sampling seed (same seed, same plane).
  std::vector<std::string> Validate() const;
};

/// The dominant plane of a depth frame (table, wall, floor) by RANSAC over a pixel grid, refined by
/// least squares on its inliers (cv::SVD). `exclude` (CV_8UC1 at depth size, optional): pixels not
/// to use (the hands). nullopt when fewer than 3 valid points or no plane with 10 % inliers.
std::optional<Plane> FitDominantPlane(const cv::Mat& depth, double depth_unit_m, const CameraIntrinsics& k,
                                      const PlaneFitParams& params = {}, const cv::Mat& exclude = {});

/// Where the ray origin + t direction (t > 0) meets the plane; nullopt when the ray is parallel to
/// it (|cos| < 1e-6) or points away from it.
std::optional<cv::Point3d> IntersectRayPlane(const cv::Point3d& origin_m, const cv::Vec3d& direction,
                                             const Plane& plane);

struct SurfaceHit {
  cv::Point3d point_m{0, 0, 0};
  cv::Point pixel{0, 0};
  int region_id = 0;  ///< Label of the hit pixel in `regions` (0 when none was given).
  double distance_m = 0;  ///< Along the ray from the origin.
};

struct RayMarchParams {
  double start_m = 0.06;    ///< Start this far from the origin (off the finger itself); >= 0.
  double max_m = 6.0;       ///< Give up beyond this; > start_m.
  double step_m = 0.01;     ///< Step along the ray; (0, 0.5].
  double tolerance_m = 0.03;  ///< A hit: the ray point is behind the depth surface by at most this
                              ///< (a larger jump is the ray passing behind an occluding edge); > 0.
  std::vector<std::string> Validate() const;
};

/// Marches along the ray through the depth map until the ray point is at or behind the observed
/// surface (within tolerance), then refines by bisection. `regions` (CV_32SC1 labels at depth size,
/// optional; see LabelDepthRegions) gives the hit's region id. `ignore` (CV_8UC1, optional): pixels
/// that cannot be hit (the pointing hand and arm).
std::optional<SurfaceHit> MarchRay(const cv::Point3d& origin_m, const cv::Vec3d& direction, const cv::Mat& depth,
                                   double depth_unit_m, const CameraIntrinsics& k,
                                   const RayMarchParams& params = {}, const cv::Mat& regions = {},
                                   const cv::Mat& ignore = {});

/// Connected regions of a depth frame: 4-neighbours join when their depths differ by less than
/// `max_step_m`; invalid pixels are label 0. Labels 1..n (CV_32SC1).
cv::Mat LabelDepthRegions(const cv::Mat& depth, double depth_unit_m, double max_step_m = 0.02);

/// Hand states of the surveillance thesis.
enum class HandState { kUnknown, kOpen, kClosed, kLasso };
std::string ToString(HandState state);  ///< unknown, open, closed, lasso

/// The state a single frame shows: lasso when the index finger alone (or index and middle, as the
/// Kinect SDK's lasso) is extended, closed with no finger, open with three or more.
HandState HandStateFromFingers(int finger_count, bool index_extended);

struct HandStateFilterParams {
  int frames_to_switch = 3;  ///< A new state is taken after this many consecutive frames showing it; 1..100.
  std::vector<std::string> Validate() const;
};

/// Hysteresis over frames: the reported state changes only when another state has been observed
/// `frames_to_switch` frames in a row, so one noisy frame does not flip it. kUnknown observations
/// neither count for a new state nor reset the current one.
class HandStateFilter {
 public:
  explicit HandStateFilter(const HandStateFilterParams& params = {});
  /// Feeds one frame's observation; returns the filtered state.
  HandState Update(HandState observed);
  HandState state() const { return state_; }

 private:
  HandStateFilterParams params_;
  HandState state_ = HandState::kUnknown;
  HandState candidate_ = HandState::kUnknown;
  int run_ = 0;
};

/// Angle between two directions, degrees (0..180).
double AngleBetweenDeg(const cv::Vec3d& a, const cv::Vec3d& b);

}  // namespace rgbdhand
