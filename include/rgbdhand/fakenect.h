#pragma once

/// \file fakenect.h  (target rgbdhand::io)
/// Replays for libfreenect's "fakenect": with
///   LD_LIBRARY_PATH=/usr/lib/x86_64-linux-gnu/fakenect FAKENECT_PATH=DIR rgbdhand run --camera kinect1
/// any libfreenect program (ours included) sees one Kinect v1 that plays DIR back. This writes such a
/// DIR from frames, so the live Kinect path can be exercised without a camera (see docs/inputs.md).

#include <filesystem>
#include <vector>

#include "rgbdhand/frame.h"

namespace rgbdhand {

/// Kinect v1 raw 11-bit disparity of a depth in metres: the inverse of KinectRawDisparityToMetres()
/// (kinect.h), rounded to the nearest raw value. Depths the Kinect cannot report (<= 0, nearer than
/// raw 0 = about 0.30 m, or beyond the table) give 2047, libfreenect's "no reading".
uint16_t KinectMetresToRawDisparity(double z_m);

/// Writes DIR/INDEX.txt and, per frame, d-<seconds>-<stamp>-<n>.pgm ("P5 640 480 65535" then
/// 640x480 little-endian raw 11-bit disparity, converted from the frame's depth) and
/// r-<seconds>-<stamp>-<n>.ppm ("P6 640 480 255" then RGB). <seconds> are the frames' timestamps:
/// fakenect sleeps between lines to reproduce them. Creates `dir` (and its parents) if needed;
/// existing replay files in it are overwritten.
/// \throws InvalidArgument unless every frame has CV_16UC1 depth and CV_8UC3 colour, both 640x480
///         (fakenect replays nothing else, and the camera source waits for both streams);
///         IoError when a file cannot be written.
void WriteFakenectReplay(const std::filesystem::path& dir, const std::vector<RgbdFrame>& frames);

}  // namespace rgbdhand
