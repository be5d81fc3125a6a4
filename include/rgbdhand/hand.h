#pragma once

/// \file hand.h
/// One hand as the toolkit reports it: its mask, contour, wrist, palm centre and size (issue 5),
/// and the fingertips and gesture that recognition adds (issue 6).
///
/// Pixels are depth-image coordinates (cv::Point: x = col, y = row; pixel centres at integers).
/// Metric quantities are in metres in the depth camera frame and only meaningful when `metric` is
/// true; with relative (non-metric) depth they are NaN and the pixel measures stand alone.

#include <limits>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace rgbdhand {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// One extended finger found on the hand's contour (issue 6).
struct Fingertip {
  cv::Point2d px{0, 0};                     ///< Tip pixel.
  cv::Point3d m{kNaN, kNaN, kNaN};          ///< Tip in metres (NaN without metric depth).
  double angle_deg = 0;                     ///< Around the palm centre, image frame: 0 = +x (right),
                                            ///< 90 = up in the image (-y).
  double length = 0;                        ///< From the palm circle, in palm radii.
  /// The finger runs out of the image: `px` is where it meets the image border, not its tip (the
  /// finger still counts; its tip is not seen).
  bool clipped = false;
};

struct HandObservation {
  int id = 0;         ///< 1..n within a frame: this hand's value in a hand label image.
  int person_id = 0;  ///< The person it belongs to; 0 = unknown.

  // --- shape (issue 5) ---
  cv::Rect bbox_px;                ///< Bounding box of `mask` in the depth image.
  cv::Mat mask;                    ///< CV_8UC1 of bbox_px's size: 255 = hand (cut at the wrist).
  /// The hand's pixels as best estimated at the depth edges (CV_8UC1 of bbox_px's size), or empty
  /// when that is `mask` itself. `mask` is the support the contour, fingers and pointing use: where
  /// the sensor lost the silhouette it takes every hole next to the hand, so that a far, thin finger
  /// stays in one piece, and is then about a pixel too wide all round. The segmenter's silhouette
  /// keeps only the holes and flying (mixed) pixels that share an edge with the hand's kept pixels
  /// and touch enough of them (the rim rule, SegmentationParams::tight_silhouette), and none of the
  /// holes the mask's closing swept in; where the frame has colour about as fine as the depth or
  /// finer, each lost or mixed pixel at the outline then goes to the side its colour is nearer
  /// (SegmentationParams::color_rim). Label images, overlays and `eval segment` use it.
  cv::Mat silhouette;
  /// Outer contour of the mask (8-connected, depth-image coordinates), ordered for the contour
  /// curve: contour[0] is the wrist end `wrist_a`; walking forward goes around the fingers and reaches
  /// the other wrist end at contour[wrist_b_index]; the points after it run along the wrist back to
  /// the start.
  std::vector<cv::Point> contour;
  int wrist_b_index = 0;
  bool wrist_found = false;        ///< A forearm was cut off (false: the mask ended before the cut
                                   ///< line; the wrist ends are then where the mask ends).
  /// Ends of the wrist line: for a hand pointing up in the image, a is the right end and b the left
  /// one, so the walk a -> b runs counter-clockwise on screen and the contour-curve angle (0 = +x,
  /// 90 = up) grows along it.
  cv::Point2d wrist_a_px{0, 0};
  cv::Point2d wrist_b_px{0, 0};
  cv::Point2d palm_center_px{0, 0};          ///< The centre used (see HandShapeParams::palm_center).
  cv::Point2d palm_center_dt_px{0, 0};       ///< Distance-transform maximum.
  cv::Point2d palm_center_erosion_px{0, 0};  ///< Iterative-erosion centre.
  double palm_radius_px = 0;  ///< Largest inscribed circle at the palm centre.
  cv::Point2d axis_dir{0, -1};  ///< Unit image direction from the wrist towards the fingers.
  int area_px = 0;

  bool metric = false;                          ///< Depth in metres was available.
  cv::Point3d palm_center_m{kNaN, kNaN, kNaN};  ///< Palm centre back-projected at the palm depth.
  double palm_radius_m = kNaN;
  double mean_depth_m = kNaN;   ///< Mean valid depth over the mask.
  double area_m2 = kNaN;        ///< Sum over mask pixels of the pixel's footprint at its depth.
  double mean_depth_units = 0;  ///< Mean valid depth over the mask in the frame's depth units
                                ///< (also set for relative depth).

  // --- recognition (issue 6) ---
  std::vector<Fingertip> fingertips;
  int finger_count = 0;
  std::string gesture;  ///< A label of the classifier's label set; empty = not classified.
  double gesture_confidence = 0;

  /// `silhouette`, or `mask` when there is none.
  const cv::Mat& Silhouette() const { return silhouette.empty() ? mask : silhouette; }
};

/// Paints hands into a CV_8UC1 label image of `size` (pixel = hand id, 0 = none), later hands over
/// earlier ones where masks overlap. The convention of the synthetic ground truth's hand masks.
cv::Mat PaintHandLabels(const std::vector<HandObservation>& hands, cv::Size size);
/// The same from each hand's Silhouette() instead of its mask (what `segment` writes).
cv::Mat PaintHandSilhouettes(const std::vector<HandObservation>& hands, cv::Size size);

}  // namespace rgbdhand
