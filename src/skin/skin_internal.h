#pragma once

// Private pieces shared by the skin sources.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/skin.h"

namespace rgbdhand::internal {

/// Index of a BGR pixel in a 2^24-entry colour table.
inline uint32_t ColourIndex(const uint8_t* bgr) {
  return (uint32_t(bgr[0]) << 16) | (uint32_t(bgr[1]) << 8) | uint32_t(bgr[2]);
}

/// Applies a 2^24-entry table to every pixel of a CV_8UC3 image (ROI-safe). Result CV_8UC1.
cv::Mat ApplyColourTable(const cv::Mat& bgr, const std::vector<uint8_t>& table);

/// log(P(c|skin) / P(c|non-skin)) per histogram bin, CV_32F bins^3 x 1, clamped to [-10, 10].
cv::Mat HistogramLogRatio(const SkinModel& model);

/// Histogram bin of a channel value.
inline int Bin(int value, int bins) { return value * bins / 256; }

/// Per-pixel forest features of a CV_8UC3 image: rows = pixels in row-major order, CV_32F.
/// `sample` (in `bgr`'s coordinates, may be empty) is the face sample that seeds the skin cluster.
cv::Mat ForestFeatures(const cv::Mat& bgr, const cv::Mat& log_ratio, int bins, const cv::Rect& sample);
constexpr int kForestFeatureCount = 22;

/// The second (auto-context) stage's features: the first stage's `features` (rows*cols x
/// kForestFeatureCount) followed by kContextOnlyCount cues read off the first stage's skin
/// probabilities `prob` (CV_32FC1, rows x cols): the probability, its box means at three scales and
/// at four offsets, its local spread and maximum, the chroma distances to this image's confident skin
/// and background by the first stage, and P against P at the face `sample` (in the probabilities'
/// coordinates, may be empty). Rows = pixels in row-major order, CV_32F.
cv::Mat ContextFeatures(const cv::Mat& features, const cv::Mat& prob, const cv::Rect& sample);
constexpr int kContextOnlyCount = 14;
constexpr int kContextFeatureCount = kForestFeatureCount + kContextOnlyCount;

/// Picks the adaptive threshold from areas measured at thresholds[i] (descending).
double PickAdaptiveThreshold(const std::vector<double>& thresholds, const std::vector<double>& areas);
std::vector<double> AdaptiveThresholdSteps(double start, double min, double step);

/// The forest's parameters for one image: `p` itself when p.adaptive_max is 0; else the threshold
/// chosen on `votes` (CV_32FC1) by the adaptive rule from p.adaptive_max down to p.threshold, with
/// sure_skin at least 0.01 above it and sure_background at least 0.01 below it.
ForestSkinParams ForestParamsForImage(const cv::Mat& votes, const ForestSkinParams& p);

}  // namespace rgbdhand::internal
