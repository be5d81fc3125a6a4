#pragma once

/// \file skeleton_io.h
/// The upper-body detector behind SkeletonEstimator (skeleton.h): OpenCV's Haar upper-body cascade
/// from Debian's opencv-data.

#include <memory>
#include <string>

#include "rgbdhand/skeleton.h"

namespace rgbdhand {

inline constexpr const char* kDefaultUpperBodyCascade =
    "/usr/share/opencv4/haarcascades/haarcascade_upperbody.xml";

/// \throws IoError naming the file when it is missing or not a cascade (the message says to install
/// Debian's opencv-data).
std::shared_ptr<UpperBodyDetector> LoadHaarUpperBodyDetector(
    const std::string& cascade_path = kDefaultUpperBodyCascade);

}  // namespace rgbdhand
