#pragma once

// Private pieces shared by the object files (namespace rgbdhand::internal).

#include <opencv2/core.hpp>

#include "rgbdhand/objects.h"

namespace rgbdhand::internal {

/// Throws InvalidArgument unless ctx's images have the right types and sizes and depth is metric.
void CheckObjectContext(const ObjectContext& ctx, const char* function);

/// Fills obj's bbox_px, mask, area, surface centre, extent and the category-free centre from a
/// region (CV_8UC1 non-zero = object) at `offset` in the depth image. false: too few valid depths.
bool MeasureObject(const ObjectContext& ctx, const cv::Mat& mask_roi, cv::Point offset,
                   const ObjectSegmentParams& p, DetectedObject& obj);

/// center_m, distance_m, center_px: the surface centre pushed back along its ray by push_m.
void SetObjectCenter(const ObjectContext& ctx, double push_m, DetectedObject& obj);

}  // namespace rgbdhand::internal
