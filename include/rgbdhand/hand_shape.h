#pragma once

/// \file hand_shape.h
/// From a rough hand region (a binary mask that may hold the forearm, holes and specks) to a
/// described hand: the de-noised mask cut at the wrist, its contour, palm centre and radius, and
/// metric size when depth is metric (issue 5). Used by the segmentation methods on depth frames
/// and directly on ready-made hand silhouettes (dataset crops).

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/hand.h"

namespace rgbdhand {

enum class PalmCenterMethod {
  kDistanceTransform,  ///< The maximum of the distance transform of the hand mask.
  kErosion,            ///< Erode until the region left is small (the contour paper); its centroid.
};
std::string ToString(PalmCenterMethod method);  ///< "dt", "erosion"
std::optional<PalmCenterMethod> PalmCenterMethodFromString(std::string_view name);

struct HandShapeParams {
  int closing_kernel_px = 5;       ///< Closing (dilate, then erode) with an ellipse this wide; 0 = off; odd, 0..31.
                                   ///< DescribeHand caps it at 0.4 palm radii (>= 3) so that the gaps
                                   ///< between the fingers of a far, small hand stay open.
  double min_chain_fraction = 0.25;  ///< Contour de-noising: contour chains shorter than this fraction of the
                                     ///< longest one are dropped (the longest is always kept); 0..1.
  bool keep_only_longest = true;   ///< Keep only the region of the longest contour chain.
  bool fill_holes = true;          ///< Fill holes inside the kept regions.
  int min_blob_area_px = 30;       ///< Regions smaller than this are dropped; >= 0.
  PalmCenterMethod palm_center = PalmCenterMethod::kDistanceTransform;
  /// kDistanceTransform: the centre is the middle of the plateau of near-maximal inscribed circles,
  /// the pixels whose distance is at least this fraction of the maximum (a palm is longer than wide,
  /// so its largest inscribed circle can slide along it, and the plain maximum drifts to the finger
  /// roots); 1 = the plain maximum. (0, 1].
  double dt_plateau_fraction = 0.9;
  /// The reported palm centre is moved this many palm radii from the chosen centre towards the
  /// wrist, along the hand axis. A hand's silhouette is widest across the knuckles (the finger roots
  /// widen it), so its largest inscribed circle sits nearer the knuckles than the middle of the palm
  /// (wrist to knuckles) where the synthetic ground truth, and anatomy, put the centre; 0 = no shift.
  /// The default is measured on the synthetic scenes (docs/segmentation.md). 0..1.
  double palm_center_wrist_shift_palm_radii = 0.45;
  /// When the wrist is cut, the reported palm centre lies instead this many palm radii from the
  /// wrist line towards the fingers, on the hand axis through the distance maximum: the palm is a
  /// little longer than wide (wrist to knuckles about 1.15 palm widths), so its middle is about
  /// 1.1 radii from the wrist, wherever the fingers pull the inscribed circle. 0 = the shift above
  /// (the default here; the segmenter's hands use 1.1, SegmentationParams::shape). 0..4.
  double palm_center_from_wrist_palm_radii = 0;
  /// The palm centre in metres lies this far behind the palm surface seen at the centre pixel, along
  /// the viewing ray (half a palm's thickness); 0 = on the surface. 0..0.1 m.
  double palm_depth_offset_m = 0.015;
  /// The palm surface that offset is taken from: the median reading of the mask's pixels between
  /// this fraction of the palm radius and the palm radius from the centre (the outer part of the
  /// palm disc), when that lies behind the median reading around the centre pixel. What stands in
  /// front of the palm at its middle (a fist's curled fingers, a thumb folded across the palm) is
  /// not the palm's surface: seen from the front, a fist's sides are at its middle's depth.
  /// 0 = the centre's median only (the rule before 2026-12-21). [0, 1).
  double palm_surface_ring_from = 0.7;
  double erosion_stop_fraction = 0.05;  ///< kErosion: stop when the region is below this fraction of the
                                        ///< original area (or would vanish); (0, 1).
  bool cut_wrist = true;           ///< Remove the forearm.
  double wrist_cut_palm_radii = 1.5;  ///< The cut is perpendicular to the hand axis, this many palm
                                      ///< radii from the palm centre on the forearm side; 0.5..4.
  /// The cut moves farther out, up to wrist_cut_max_palm_radii, to where the mask first narrows
  /// below this fraction of the palm's width (two palm radii) on its way from the palm centre along
  /// the forearm: the wrist. Fingers held together stretch the plateau of the distance maximum
  /// towards the knuckles, and the fixed cut then runs through the lower palm. A narrowing nearer
  /// than wrist_cut_palm_radii leaves the fixed cut; none within reach cuts at the maximum.
  /// 0 = the fixed cut only (the default here, for dataset crops; the segmenter's hands use 0.7,
  /// SegmentationParams::shape; docs/segmentation.md). [0, 1).
  double wrist_narrowing_fraction = 0;
  double wrist_cut_max_palm_radii = 2.0;  ///< See wrist_narrowing_fraction; 0.5..4 (below wrist_cut_palm_radii
                                          ///< the fixed cut stands).
  /// The cut then moves to the wrist crease, where the depth along the hand axis peaks: the palm's
  /// lower edge and the forearm's end both curve away from the camera, and the slab between them is
  /// farther than the two slabs on either side by at least this much, metres. Searched from
  /// wrist_crease_before_palm_radii before the cut above to wrist_crease_beyond_palm_radii beyond it
  /// (not past the mask's end); no such slab leaves the cut. Metric depth only. 0 = off (the
  /// default here; the segmenter's hands use 0.003, SegmentationParams::shape, not those of a dataset's hand crop;
  /// docs/segmentation.md).
  /// [0, 0.05].
  double wrist_crease_m = 0;
  double wrist_crease_before_palm_radii = 0.5;  ///< See wrist_crease_m; [0, 2].
  double wrist_crease_beyond_palm_radii = 1.0;  ///< See wrist_crease_m; [0, 2].
  /// A mask that reaches too little beyond the cut for one (min_forearm_palm_radii_unhinted), with
  /// its forearm side inferred from the shape, is still cut where the depth along the hand axis steps
  /// back by at least this much, metres, from wrist_step_from_palm_radii on: a raised hand's forearm
  /// runs behind it. The step is the first slab across the axis whose median lies this far behind the
  /// mean of the two slabs before it, and so does the next slab; the cut goes just before it. Metric
  /// depth only. 0 = off (the default here; the segmenter's hands use 0.008, not those of a dataset's
  /// hand crop). [0, 0.2].
  double wrist_step_m = 0;
  double wrist_step_from_palm_radii = 1.0;  ///< See wrist_step_m; [0, 4].
  /// See wrist_step_m: the cut removes at most this many palm radii of the mask's length, a stub of
  /// forearm; a longer part at another depth is a finger (a y's thumb or little finger held out
  /// along the axis). [0, 4].
  double wrist_step_max_removed_palm_radii = 1.0;
  double min_forearm_palm_radii = 0.3;  ///< No cut (wrist_found = false) when the mask extends less than
                                        ///< this beyond the cut line and the forearm side is known (an arm
                                        ///< hint, or the mask touches the frame border); >= 0.
  double min_forearm_palm_radii_unhinted = 1.2;  ///< The same when the side is inferred from the shape
                                                 ///< alone (the mask may end at the wrist); >= 0.

  std::vector<std::string> Validate() const;
};

/// Contour-length de-noising and clean-up of a binary mask (CV_8UC1, non-zero = in): closing,
/// 8-connected outer contours, the short chains dropped (or all but the longest), holes filled,
/// small blobs dropped. Returns a CV_8UC1 0/255 mask of the same size. May be an ROI; not modified.
cv::Mat CleanHandMask(const cv::Mat& mask, const HandShapeParams& params = {});

struct PalmCenter {
  cv::Point2d px{0, 0};
  double radius_px = 0;  ///< Distance from px to the nearest background pixel.
  bool found = false;    ///< False for an empty mask.
};
/// Distance-transform maximum (cv::distanceTransform, L2, exact): the pixel nearest the centroid
/// of the pixels whose distance is at least `plateau_fraction` of the maximum (1 = of the tied
/// maxima only). Radius = the distance at that pixel.
PalmCenter PalmCenterByDistanceTransform(const cv::Mat& mask, double plateau_fraction = 1.0);
/// Iterative erosion with a 3x3 cross until the region left is below `stop_fraction` of the area
/// (or the next erosion would empty it); the centroid of what is left. Radius from the distance
/// transform at that point.
PalmCenter PalmCenterByErosion(const cv::Mat& mask, double stop_fraction = 0.05);

/// Where the depth of a hand comes from, for the metric measures.
struct HandDepth {
  cv::Mat depth;              ///< CV_16UC1 full depth frame (0 = invalid); empty = no depth at all.
  double depth_unit_m = 0;    ///< Metres per unit; <= 0 = relative depth (no metric measures).
  CameraIntrinsics intrinsics;  ///< Of the depth camera (used when depth_unit_m > 0).
};

/// Describes a hand region. `mask` is CV_8UC1 (non-zero = in) of `bbox_px`'s size, placed at
/// bbox_px in the depth image (pass bbox {0, 0, cols, rows} for a whole-image mask). It is cleaned
/// (CleanHandMask), the palm centre found, the wrist cut, and the result described.
/// The forearm side is found along the principal axis of the mask through the palm centre (the
/// distance-transform maximum): towards `arm_hint_px` when given (a depth-image point on the
/// forearm side, for example where the region joins the rest of the person); else, when
/// `depth.depth` is empty (a dataset crop, where the arm enters from the border), towards where the
/// mask touches the crop's border; else away from the fingers (what an opening with a disc of a palm
/// radius removes, when that is a fair share of the mask); else towards an end cut flat like an arm
/// (one wide run at its extremity, where fingers end in narrow tips); else the end reaching farther.
/// The cut is perpendicular to the axis at wrist_cut_palm_radii palm radii from the centre, or
/// farther out where the mask narrows to a wrist (wrist_narrowing_fraction); the palm centre and
/// radius are then measured again on the cut mask, and the reported centre placed from the wrist
/// line (palm_center_from_wrist_palm_radii).
/// Returns nullopt when nothing is left after cleaning.
std::optional<HandObservation> DescribeHand(const cv::Mat& mask, const cv::Rect& bbox_px,
                                            const HandDepth& depth, const HandShapeParams& params = {},
                                            std::optional<cv::Point2d> arm_hint_px = std::nullopt);

}  // namespace rgbdhand
