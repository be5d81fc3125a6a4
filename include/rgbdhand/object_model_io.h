#pragma once

/// \file object_model_io.h  (target rgbdhand::io)
/// Object model files (train objects; issue 9): OpenCV FileStorage YAML written without base64 and
/// read back through the project's FileStorage checks (file_storage_check.h), holding a format
/// version, the label set, the feature and segmentation parameters, the standardisation and the
/// linear SVM.

#include <filesystem>
#include <string>
#include <vector>

#include "rgbdhand/objects.h"

namespace rgbdhand {

/// Writes atomically (a temporary file renamed into place). \throws IoError.
void SaveObjectModel(const std::filesystem::path& path, const ObjectModel& model);
/// \throws IoError (missing, unreadable, malformed or not an object model; the message names the
/// file and what is wrong).
ObjectModel LoadObjectModel(const std::filesystem::path& path);

/// One real training sample of an object manifest.
struct ObjectSample {
  std::filesystem::path depth;  ///< 16-bit depth PNG.
  std::filesystem::path mask;   ///< Object mask PNG at depth size, non-zero = object.
  std::string label;
  std::filesystem::path color;  ///< Optional colour registered to depth (empty = none).
  double depth_unit_m = 0.001;  ///< Metres per depth unit.
  int line = 0;                 ///< Manifest line, for messages.
};

/// Reads an object manifest: CSV with a header naming the columns depth, mask, label and optionally
/// color and depth_unit_m (default 0.001), in any order; paths are relative to the manifest's folder.
/// \throws IoError naming the file and line (missing column, wrong cell count, empty label, bad unit,
/// no samples).
std::vector<ObjectSample> ReadObjectManifest(const std::filesystem::path& manifest);

}  // namespace rgbdhand
