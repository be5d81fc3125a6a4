#pragma once

// Private pieces shared by the segmentation files (namespace rgbdhand::internal).

#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/segmentation.h"

namespace rgbdhand::internal {

/// How to read a depth frame: metric (unit > 0) or relative.
struct DepthScale {
  bool metric = false;
  double unit_m = 0;  ///< Metres per unit when metric.
  CameraIntrinsics k;
  int rows = 0;

  /// A length in metres (metric) or a fraction of the image height (relative), as pixels at a depth.
  double Pixels(double metres, double fraction, double depth_units) const {
    if (metric) return metres * k.fx / std::max(depth_units * unit_m, 0.05);
    return fraction * rows;
  }
  /// A depth threshold in units.
  double Units(double metres, double units) const { return metric ? metres / unit_m : units; }
};

/// People plus the label image (person id per pixel) and, per person, whether it is person-sized
/// (false: the fallback layer of a scene without people, e.g. a hand crop).
struct PeopleResult {
  std::vector<Person> people;
  cv::Mat labels;  ///< CV_8UC1 at depth size.
};

PeopleResult FindPeople(const cv::Mat& depth, const DepthScale& scale, const SegmentationParams& params);

/// Adds to `mask` (CV_8UC1, in place) the depth holes (`depth` == 0, CV_16UC1 of the same size)
/// within `radius_px` of it: chessboard distance for `connectivity` 8, city-block for 4. A depth
/// camera loses most pixels along a silhouette, on both sides of it: the hand's own rim and the
/// background's rim next to it. A rim hole of the hand touches the hand's valid interior across an
/// edge; one of the background touches it only across the hand's rim, which is mostly holes itself,
/// or at a corner. So 4 keeps the background's rim out, where 8 takes much of it in through the
/// corners (a mask a pixel too wide all round); but 8 keeps a thin, mostly lost finger in one piece.
/// 0 = nothing added.
void AddDepthHoles(cv::Mat& mask, const cv::Mat& depth, int radius_px, int connectivity);

/// The tight variant (`SegmentationParams::tight_edges`): a pixel within `radius_px` (chessboard)
/// of `mask` joins it when it is a depth hole or a reading behind every mask pixel of its 3x3
/// neighbourhood (a mixed, "flying" pixel between the region and what lies behind it), and at least
/// two of its eight neighbours are mask pixels. The hand's own rim touches the hand's valid
/// interior along a whole side (three mask neighbours); the background's rim touches only the
/// hand's rim, whose pixels a ToF camera mostly loses or mixes, so it rarely has two. Readings in
/// front of the region never join. 0 = nothing added.
void AddTightEdges(cv::Mat& mask, const cv::Mat& depth, int radius_px);

/// The silhouette's rim rule (`HandObservation::silhouette`): a depth hole or a flying pixel (a
/// reading behind every mask pixel of its 3x3 neighbourhood) joins `mask` when at least one of its
/// four edge neighbours is a mask pixel and 2 x (edge neighbours in the mask) + (corner neighbours
/// in the mask) >= 3, all counted on `mask` as given (one pass, one pixel deep). A ToF camera loses
/// or mixes the pixels on both sides of a silhouette, each side one pixel wide. A pixel of the
/// hand's own rim shares an edge with the hand's valid interior (on a straight edge one edge and two
/// corner neighbours, on a 45-degree edge two edge neighbours); a pixel of the background's rim
/// touches the interior at most through one corner (45-degree edges) and otherwise only the hand's
/// rim, whose pixels are mostly lost, so it joins only where two or more of those kept their
/// depth. The "two of eight" rule of AddTightEdges takes that corner plus any one kept rim pixel.
void AddRimPixels(cv::Mat& mask, const cv::Mat& depth);

/// Where a hand's silhouette ends at its wrist cut: pixels whose distance along `dir` (unit, from
/// the wrist towards the fingers) from the line through `point` is under `guard_px` are left alone.
struct RimWrist {
  bool found = false;
  cv::Point2d point{0, 0};
  cv::Point2d dir{0, -1};
};

/// The colour rule of ColorRimParams, in place on `silhouette` (CV_8UC1 0/255 of `bbox`'s size, in
/// the depth frame). `kept` (CV_8UC1 in `kept_roi`) is the region's pixels with a reading: the hand
/// colours are those of the silhouette's kept pixels, the background colours those of the pixels
/// two or more pixels out of the silhouette that are not kept. A candidate (a hole or a reading
/// that is not kept, in the bbox, within one pixel of the silhouette) is looked up in `color` at
/// the projection of its ray at the hand's local depth (the mean of the kept readings within 4
/// pixels, else of all of them) through `calibration`, bilinearly. Only metric depth.
void ColorRim(cv::Mat& silhouette, cv::Rect bbox, const cv::Mat& kept, cv::Rect kept_roi, const cv::Mat& depth,
              double depth_unit_m, const RgbdCalibration& calibration, const cv::Mat& color, const RimWrist& wrist,
              const ColorRimParams& params);

}  // namespace rgbdhand::internal
