#pragma once

// Tiny synthetic scenes with exact ground truth for the foundation tests: planes and boxes seen by
// a pinhole depth camera, colour images whose pixels encode their own coordinates, and small
// recordings written with the project's own writer.

#include <filesystem>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/frame.h"
#include "rgbdhand/hand.h"
#include "rgbdhand/synth.h"

namespace rgbdhand::test {

/// A calibration with small images (fast tests): depth 64x48, colour 128x96, and the given
/// extrinsics. Colour focal length is twice the depth one, so one depth pixel covers 2x2 colour pixels
/// on a plane at the depth camera's distance.
RgbdCalibration SmallCalibration(const Extrinsics& depth_to_color = {}, double depth_unit_m = 0.001);

/// Depth (CV_16UC1) of a fronto-parallel plane at z_m for intrinsics k.
cv::Mat PlaneDepth(const CameraIntrinsics& k, double z_m, double depth_unit_m);

/// Colour image whose pixel (row, col) is (B, G, R) = (col % 256, row % 256, 128).
cv::Mat CoordinateColor(cv::Size size);

/// Depth plane at `background_m` with a box (rectangle `box`) at `box_m`, 16-bit.
cv::Mat BoxOnPlaneDepth(cv::Size size, const cv::Rect& box, double box_m, double background_m,
                        double depth_unit_m);

/// A frame of the box scene under `calibration`, colour the coordinate pattern.
RgbdFrame BoxFrame(const RgbdCalibration& calibration, int index, int64_t timestamp_us);

/// Writes `n` frames of the box scene (box moving one pixel per frame) to `dir` with the
/// project's writer; colour timestamps are depth timestamps + color_offsets_us[i % size].
void WriteBoxRecording(const std::filesystem::path& dir, const RgbdCalibration& calibration, int n,
                       const std::vector<int64_t>& color_offsets_us = {0}, bool with_ground_truth = false);

/// A deep copy of `m` embedded in a larger image, returned as a non-contiguous ROI view.
cv::Mat AsRoi(const cv::Mat& m);

/// The ground-truth mask of hand `hand_id` of a synthetic frame, described as the segmenter
/// describes its regions (DescribeHand on the mask's box with the frame's depth, no arm hint);
/// nullopt when the hand has no pixel or no hand shape.
std::optional<HandObservation> DescribeTruthHand(const SynthFrame& frame, int hand_id);

}  // namespace rgbdhand::test
