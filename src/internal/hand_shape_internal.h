#pragma once

// Internal pieces of hand_shape.cpp that tests check directly.

#include <initializer_list>
#include <optional>

#include <opencv2/core.hpp>

#include "rgbdhand/hand_shape.h"

namespace rgbdhand::internal {

/// DescribeHand's closing kernel for a raw hand mask (CV_8UC1, 0 / non-zero, with a background
/// border): min(kernel_px, max(3, (int(0.4 r) - 1) | 1)) for r the mask's largest exact Euclidean
/// distance to the background, so that closing does not bridge the gaps between the fingers of a
/// small (far) hand. Computed from the cheap city-block transform wherever that decides it.
int ClosingKernelFor(const cv::Mat& raw, int kernel_px);

/// The exact city-block (L1) distance transform of a padded mask (0 / non-zero, a background
/// border all round): 8-bit, exact while a distance cannot reach 255 (an L1 distance inside the
/// mask is at most half its smaller side), or 32-bit integers for larger masks.
cv::Mat CityBlock(const cv::Mat& padded);

/// Distances over a box of an image: `dist` (CV_32F) is box-sized; 0 outside the box.
struct NearMaxDistance {
  cv::Mat dist;
  cv::Rect box;
  float At(cv::Point p) const { return box.contains(p) ? dist.at<float>(p - box.tl()) : 0.f; }
};

/// The exact Euclidean distances (CV_32F, cv::DIST_MASK_PRECISE) of a padded mask where its maximum
/// and the plateau of near-maximal values (>= `plateau` x maximum) can lie, and at the `keep`
/// pixels; 0 elsewhere (the box bounds them). `l1` is CityBlock(padded). Pixel by pixel D2 <= D1 <= sqrt(2) D2, so the
/// maximum of D2 is at least max D1 / sqrt(2), and a plateau pixel has D1 >= D2 >= plateau x max D1 /
/// sqrt(2): only those pixels are candidates. A candidate's nearest background pixel lies within
/// D2 <= max D1 of it, so the exact transform of the candidates' box grown by max D1 + 1 gives
/// their distances exactly (the precise transform is the distance to the nearest background pixel
/// of the image it is given); on a hand that box is its core, a fraction of the mask's box. The
/// float distances are correctly rounded square roots of whole squared distances, so they never
/// exceed D1; the candidates' bound keeps a margin for that rounding and for a plateau threshold
/// 1e-4 below plateau x maximum.
NearMaxDistance DistanceNearMax(const cv::Mat& padded, const cv::Mat& l1, double plateau,
                                std::initializer_list<cv::Point> keep = {});

/// DescribeHand without the contour and its wrist ends (contour empty, wrist_b_index 0), and
/// without the erosion centre unless it is the centre used (palm_center_erosion_px is then the
/// distance-transform centre): for a second, tighter mask of a hand whose palm centre alone is
/// wanted (the segmenter's palm mask, SegmentationParams::palm_holes_connectivity). Everything else
/// is DescribeHand's, exactly.
std::optional<HandObservation> DescribePalm(const cv::Mat& mask, const cv::Rect& bbox_px, const HandDepth& depth,
                                            const HandShapeParams& params, std::optional<cv::Point2d> arm_hint_px);

}  // namespace rgbdhand::internal
