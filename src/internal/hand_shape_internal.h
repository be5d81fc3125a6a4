#pragma once

// Internal pieces of hand_shape.cpp that tests check directly.

#include <opencv2/core.hpp>

namespace rgbdhand::internal {

/// DescribeHand's closing kernel for a raw hand mask (CV_8UC1, 0 / non-zero, with a background
/// border): min(kernel_px, max(3, (int(0.4 r) - 1) | 1)) for r the mask's largest exact Euclidean
/// distance to the background, so that closing does not bridge the gaps between the fingers of a
/// small (far) hand. Computed from the cheap city-block transform wherever that decides it.
int ClosingKernelFor(const cv::Mat& raw, int kernel_px);

}  // namespace rgbdhand::internal
