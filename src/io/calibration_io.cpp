#include <exception>
#include <fstream>
#include <system_error>

#include "io/file_storage_check.h"
#include "rgbdhand/calibration_io.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"

namespace rgbdhand {

namespace fs = std::filesystem;

RgbdCalibration ReadCalibration(const fs::path& path) {
  const std::string text = ReadTextFile(path);
  if (text.empty()) throw IoError("calibration " + path.string() + ": file is empty");
  // OpenCV's YAML parser hangs on some malformed text: check it first (file_storage_check.h).
  if (const std::string problem = internal::FileStorageTextProblem(text); !problem.empty()) {
    throw IoError("calibration " + path.string() + ": not valid YAML (" + problem + ")");
  }
  try {
    return CalibrationFromYaml(text, "calibration " + path.string());
  } catch (const InvalidArgument& e) {
    throw IoError(e.what());  // a bad file is an input problem, not a caller's contract violation
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    // cv::FileStorage's YAML parser throws std::length_error (and the like) on some malformed
    // text, which CalibrationFromYaml does not catch (fuzzing, issue 10).
    throw IoError("calibration " + path.string() + ": not valid YAML (" + e.what() + ")");
  }
}

void WriteCalibration(const fs::path& path, const RgbdCalibration& calibration) {
  ThrowIfInvalid(calibration.Validate(), "WriteCalibration");
  const std::string text = CalibrationToYaml(calibration);
  WriteFileAtomically(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.close();
    if (!out) throw IoError("cannot write calibration " + path.string());
  });
}

RgbdCalibration ResolveCalibration(const std::string& preset_or_path) {
  if (auto preset = CameraPresetFromString(preset_or_path)) return PresetCalibration(*preset);
  std::error_code ec;
  if (!fs::exists(preset_or_path, ec)) {
    std::string names;
    for (const auto& n : CameraPresetNames()) names += (names.empty() ? "" : ", ") + n;
    throw IoError("calibration '" + preset_or_path + "' is neither a preset (" + names +
                  ") nor an existing file");
  }
  return ReadCalibration(preset_or_path);
}

}  // namespace rgbdhand
