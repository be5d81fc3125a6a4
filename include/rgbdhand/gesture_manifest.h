#pragma once

/// \file gesture_manifest.h  (target rgbdhand::io)
/// Gesture sample manifests: `id,subject,label,color,depth,hand_crop,depth_unit_m` (paths relative
/// to the manifest; an empty cell = absent; depth_unit_m a number of metres or `relative`).

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/frame.h"

namespace rgbdhand {

struct GestureSample {
  std::string id;
  std::string subject;
  std::string label;
  std::filesystem::path color;      ///< Absolute (made so from the manifest's folder); empty = absent.
  std::filesystem::path depth;      ///< Empty = absent.
  std::filesystem::path hand_crop;  ///< Empty = absent.
  double depth_unit_m = 0;          ///< Metres per depth unit; 0 = relative (not metric).
  int line = 0;                     ///< Line in the manifest (for messages).
};

/// Reads a manifest. CRLF tolerated; the header must hold the seven columns (in any order; extra
/// columns ignored). \throws IoError naming the file and line (missing file, wrong header, wrong cell
/// count, bad depth_unit_m, duplicate id, no samples). Files are not opened here.
std::vector<GestureSample> ReadGestureManifest(const std::filesystem::path& manifest);

/// The sample's depth as an RgbdFrame: depth CV_16UC1 with depth_unit_m set (0 for relative depth),
/// colour when the sample has one of the depth's size (the ASL crops; colour of another size is not
/// registered to the depth and is left out), and a calibration: Kinect v1's focal length (the ASL
/// recordings) centred on the image when the depth is metric and smaller than 320x240 (a crop),
/// else generic 60-degree intrinsics at the depth size.
/// 8-bit depth (relative sets) is widened to 16 bits as value + 1 where value < 255 and 0 (invalid)
/// where value = 255 (the saturated far speckle), so relative depth keeps "0 = invalid".
/// \throws IoError naming the file when it is missing or unreadable, or the sample has no depth.
RgbdFrame ReadGestureFrame(const GestureSample& sample);

/// The hand-crop silhouette as CV_8UC1 0/255: hand where the grey value is > `threshold` (alpha and
/// colour channels dropped). The default suits the Senz3D crops, which hold the hand's normalised
/// depth (mostly 90..170) over a background below 32, so 127 would lose most of the hand.
/// \throws IoError when the sample has no crop or the file is missing or unreadable.
cv::Mat ReadGestureCrop(const GestureSample& sample, int threshold = 48);

}  // namespace rgbdhand
