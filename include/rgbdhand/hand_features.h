#pragma once

/// \file hand_features.h
/// Features of a described hand (issue 6; docs/gestures.md): the centre-distance curve, finger
/// segments and fingertips (threshold decomposition and the Lasso sweep), the FEMD signature and
/// distance, and 3D central moments.
///
/// Angles: the curve's angle is measured around the palm centre from the wrist direction, counter-
/// clockwise as seen on screen (image y down, so "counter-clockwise" uses (x, -y)), in [0, 360).
/// The curve walks the contour from the wrist end at small angles to the wrist end at large angles.
/// Fingertip::angle_deg is the absolute image angle (0 = +x, 90 = up), as hand.h defines it.

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/hand.h"
#include "rgbdhand/hand_shape.h"

namespace rgbdhand {

struct CurveParams {
  double step_deg = 1.0;  ///< Angular resampling step, degrees; 0.25..10 (360 / step bins).
  std::vector<std::string> Validate() const;
};

/// The centre-distance curve of one hand.
struct CenterDistanceCurve {
  double step_deg = 1;
  std::vector<double> distance;        ///< Per bin i (angle (i + 0.5) step from the wrist): the largest
                                       ///< contour distance from the palm centre there, in palm radii;
                                       ///< 0 where no contour point falls (wrist gap).
  std::vector<cv::Point2d> point_px;   ///< The contour point (depth-image px) behind each bin.
  std::vector<bool> filled;            ///< The bin holds a contour point (else interpolated or gap).
  /// The walk itself, before resampling: contour points from wrist_a to wrist_b (the whole closed
  /// contour when there is no wrist cut), their distance (palm radii) and wrist-relative angle.
  std::vector<cv::Point2d> walk_px;
  std::vector<double> walk_distance;
  std::vector<double> walk_angle_deg;
  bool walk_closed = false;  ///< No wrist cut: the walk is a closed loop.
  cv::Point2d center_px{0, 0};
  double radius_px = 0;
  double metres_per_px = 0;      ///< At the hand (palm radius in metres / in px); 0 without metric depth.
  double wrist_angle_deg = 270;  ///< Image angle (0 = +x, 90 = up) of the wrist direction.
  bool empty() const { return distance.empty(); }
  /// Angle of bin i from the wrist direction, degrees.
  double AngleDeg(int i) const { return (i + 0.5) * step_deg; }
  /// Absolute image angle (0 = +x, 90 = up) of a wrist-relative angle.
  double ImageAngleDeg(double curve_angle_deg) const;
};

/// The curve of `hand` (contour, palm_center_px, palm_radius_px, wrist points or axis_dir).
/// Empty when the hand has no contour or no palm radius.
CenterDistanceCurve ComputeCenterDistanceCurve(const HandObservation& hand, const CurveParams& params = {});

enum class FingerMethod {
  kThreshold,  ///< Curve parts above a height threshold are fingers (the FEMD paper).
  kLasso,      ///< The Lasso sweep (the contour paper, Algorithm 2), along the contour walk.
};
std::string ToString(FingerMethod method);  ///< "threshold", "lasso"
std::optional<FingerMethod> FingerMethodFromString(std::string_view name);

struct FingerParams {
  FingerMethod method = FingerMethod::kLasso;
  double threshold = 1.6;        ///< Threshold decomposition: height, palm radii; 1..4. Also the FEMD
                                 ///< signature's cut level.
  double rope_length = 0.75;     ///< Lasso: rope length (about a finger's width), palm radii; 0.1..3.
  double min_tip = 1.45;         ///< Lasso: a peak nearer the centre than this is no finger; palm radii.
  double min_height = 0.5;       ///< Lasso: the pillar the rope closed on (tip to the rope's midpoint) must
                                 ///< be this long; palm radii.
  double min_mean_width = 0.35;  ///< Lasso: the pillar's mean width (area / length) must reach this
                                 ///< fraction of the rope; rejects noise spikes; 0..1.
  double rise_eps = 0.03;        ///< Lasso: a side is suspended when the contour rises by more than this
                                 ///< (palm radii) beyond its cursor; 0..0.5.
  double tip_band = 0.1;         ///< The tip is the centroid of the finger's contour points within this
                                 ///< (palm radii) of its farthest one; 0..1.
  double wrist_margin_deg = 20;  ///< No finger tip within this many degrees of the wrist; 0..90.
  int max_fingers = 5;           ///< Keep at most this many (the tallest); 1..10.
  /// Lasso, touching fingers (a flat hand, four held together): the rope tightens on the block's top
  /// and the pillar is too short. The peaks left over are swept again with a rope as wide as the
  /// block and a rise tolerance that passes the notches between touching fingertips; a pillar that
  /// is then long enough is split into round(mean width / finger_width) fingers (at least 2).
  /// Off by default: on the synthetic hands a fist's outline makes the same wide pillars (docs).
  bool split_wide = false;
  double finger_width = 0.45;    ///< One finger's width, palm radii (distal phalanx ~17 mm, palm radius
                                 ///< ~38 mm); 0.1..2.
  double wide_rope_length = 2.6; ///< The wide sweep's rope, palm radii; > rope_length, <= 6.
  double wide_rise_eps = 0.3;    ///< The wide sweep's rise tolerance, palm radii (a fingertip notch is
                                 ///< about a finger radius deep, a valley between spread fingers ~1); 0..1.
  double wide_base = 1.2;        ///< The wide sweep stops on a side where the contour comes nearer the
                                 ///< palm centre than this (palm radii): the block's root; 0..3.
  /// Lasso, touching fingers: a peak left over is a finger when it reaches this fraction of the
  /// farthest accepted tip and lies between two notches a finger's width apart (docs); 0 = off; 0..1.
  double block_ratio = 0.85;
  double notch_depth = 0.05;      ///< ... each notch this deep below the tip, palm radii; 0..1.
  double finger_width_m = 0.018;  ///< A finger's width in metric depth, m; (0, 0.1].
  std::vector<std::string> Validate() const;
};

/// One finger on the curve.
struct FingerSegment {
  int begin = 0;   ///< First bin.
  int end = 0;     ///< Last bin (inclusive).
  int tip = 0;     ///< Bin of the tip (the segment's maximum).
  double tip_distance = 0;  ///< Distance of the tip from the palm centre, palm radii.
  double height = 0;        ///< Threshold: above the threshold; Lasso: tip to the rope's midpoint; palm radii.
  double area = 0;          ///< Of the curve above the base level, palm radii x radians (FEMD weight).
  cv::Point2d tip_px{0, 0}; ///< The tip's contour point.
  int walk_begin = -1, walk_end = -1, walk_tip = -1;  ///< Lasso: the rope's ends and the tip on the walk.
};

std::vector<FingerSegment> FindFingersThreshold(const CenterDistanceCurve& curve, const FingerParams& params);
std::vector<FingerSegment> FindFingersLasso(const CenterDistanceCurve& curve, const FingerParams& params);
/// Dispatches on params.method. Segments in curve order.
std::vector<FingerSegment> FindFingers(const CenterDistanceCurve& curve, const FingerParams& params);

/// Fingertips of the segments: tip px, image angle, length (tip distance - 1, palm radii), and the tip
/// in metres when `depth` is metric (depth at the tip, the median of valid readings in a small window
/// inside the mask, back-projected).
std::vector<Fingertip> MakeFingertips(const CenterDistanceCurve& curve, const std::vector<FingerSegment>& segments,
                                      const HandObservation& hand, const HandDepth& depth);

/// Curve + fingers + tips, written into a copy of `hand` (fingertips, finger_count).
HandObservation AddFingertips(const HandObservation& hand, const HandDepth& depth, const CurveParams& curve_params = {},
                              const FingerParams& finger_params = {});

// ---- FEMD ------------------------------------------------------------------------------------

/// One finger cluster of an FEMD signature.
struct FemdCluster {
  double begin_deg = 0;  ///< Angular interval on the curve (wrist-relative).
  double end_deg = 0;
  double weight = 0;     ///< The finger's area on the curve (palm radii x radians) / 2 pi.
  double center_deg() const { return 0.5 * (begin_deg + end_deg); }
};
using FemdSignature = std::vector<FemdCluster>;

struct FemdParams {
  double beta = 0.5;  ///< FEMD = beta E_move + (1 - beta) E_empty; 0..1.
  std::vector<std::string> Validate() const;
};

/// Signature of the segments: each segment's interval and its area (FingerSegment::area) / 2 pi.
FemdSignature MakeFemdSignature(const CenterDistanceCurve& curve, const std::vector<FingerSegment>& segments);
/// FEMD = beta E_move + (1 - beta) E_empty. E_move = sum f_ij d_ij, the earth mover's work (cv::EMD
/// with the ground distance d_ij = |centre_i - centre_j| / 360 deg), E_empty = |sum w_a - sum w_b|, the
/// finger mass left unmatched. 0 for identical signatures; empty signatures allowed.
double Femd(const FemdSignature& a, const FemdSignature& b, const FemdParams& params = {});

// ---- 3D central moments ----------------------------------------------------------------------

struct MomentParams {
  double relative_depth_scale = 1.0;  ///< Relative depth: pixels per depth unit for the third coordinate.
  int max_points = 4000;              ///< Subsample to at most this many points (deterministic stride).
  std::vector<std::string> Validate() const;
};

/// The principal axes of a 3D point set (the hand frame of the moments, the pointing axis).
struct PrincipalAxes {
  cv::Point3d center_m{0, 0, 0};                ///< Mean point (metres for metric points).
  cv::Vec3d eigenvalues{0, 0, 0};               ///< Of the covariance, descending, >= 0.
  std::array<cv::Vec3d, 3> eigenvectors{};      ///< Unit, matching eigenvalues (signs as cv::eigen gives).
  int count = 0;
};
/// \throws InvalidArgument when fewer than 3 points are given.
PrincipalAxes ComputePrincipalAxes(const std::vector<cv::Point3d>& points);

/// The hand's points: metres (BackProject) when depth is metric; (col, row, depth units x scale) when
/// the depth is relative; (col, row, 0) when there is no depth (a silhouette).
std::vector<cv::Point3d> HandPoints(const HandObservation& hand, const HandDepth& depth, const MomentParams& params = {});

inline constexpr int kMomentFeatureCount = 13;
/// Rotation- and translation-invariant moments of a point set: centre and covariance; the
/// eigenvectors (largest first; axes 1 and 2 signed so the third moment along them is >= 0, axis 3 =
/// axis 1 x axis 2) are the hand frame. Features: sqrt(l2 / l1), sqrt(l3 / l1), the ten third-order
/// central moments in that frame normalised by the axes' standard deviations, and log(sqrt(l1))
/// (scale; metres or pixels). Fewer than 4 points: all zero.
std::vector<double> CentralMoments3d(const std::vector<cv::Point3d>& points);

}  // namespace rgbdhand
