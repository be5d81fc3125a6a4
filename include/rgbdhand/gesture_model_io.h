#pragma once

/// \file gesture_model_io.h  (target rgbdhand::io)
/// Gesture model files (issue 6): one cv::FileStorage YAML (or JSON by extension) holding the format
/// version, the classifier kind, the label set, every parameter, and the model (FEMD templates, tree
/// nodes, or the standardisation and the cv::ml::SVM, large matrices in base64).

#include <filesystem>

#include "rgbdhand/gesture_classifier.h"

namespace rgbdhand {

/// Writes atomically. \throws IoError when the file cannot be written.
void SaveGestureModel(const std::filesystem::path& path, const GestureModel& model);

/// \throws IoError naming the file when it is missing, unreadable, of another format or version.
GestureModel LoadGestureModel(const std::filesystem::path& path);

}  // namespace rgbdhand
