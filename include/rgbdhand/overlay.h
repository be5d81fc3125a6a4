#pragma once

/// \file overlay.h  (target rgbdhand::io)
/// The picture of one FrameResult: on the left the colour frame sampled at depth resolution (or the
/// depth in grey when there is no colour) with each hand's mask tinted in its track's colour, its
/// contour, palm circle, fingertips, a label (track id, gesture, confidence, finger count), the
/// pointing ray and its hit point, and the people's boxes; on the right the depth map in a colour
/// map (near = warm) with the same outlines and rays. Events of the frame are written along the top.

#include <opencv2/core.hpp>

#include "rgbdhand/frame.h"
#include "rgbdhand/pipeline.h"

namespace rgbdhand {

struct OverlayOptions {
  bool depth_panel = true;     ///< Add the colour-mapped depth panel on the right.
  double min_depth_m = 0.5;    ///< Colour-map range, metres (relative depth: the frame's own range).
  double max_depth_m = 4.5;
  int scale = 1;               ///< Upscale the panels (1..4) so small hands stay readable.
  bool people = true;          ///< People's boxes.
  bool timings = true;         ///< Frame number and total time in the corner.
  double ray_length_m = 0.6;   ///< Drawn length of a ray without a hit.
};

/// \throws InvalidArgument when the frame's depth is not CV_16UC1 at its calibration's size.
cv::Mat RenderOverlay(const RgbdFrame& frame, const FrameResult& result, const OverlayOptions& options = {});

/// A distinct, stable BGR colour for an id (track ids keep their colour over the sequence).
cv::Scalar IdColor(int id);

}  // namespace rgbdhand
