// libFuzzer target: calibration YAML (ReadCalibration, calibration_io.h; CalibrationFromYaml,
// camera.h). Input: the calibration.yml file. A calibration that reads must also survive
// CalibrationToYaml -> CalibrationFromYaml ("everything rgbdhand writes it can read back").

#include "fuzz_common.h"
#include "rgbdhand/calibration_io.h"
#include "rgbdhand/camera.h"
#include "rgbdhand/error.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path file = rgbdhand::fuzz::WorkDir() / "calibration.yml";
  rgbdhand::fuzz::WriteBytes(file, data, size);
  rgbdhand::RgbdCalibration calibration;
  try {
    calibration = rgbdhand::ReadCalibration(file);
  } catch (const rgbdhand::Error&) {
    return 0;
  }
  // Round trip: must not throw (an exception here escapes and is reported).
  const rgbdhand::RgbdCalibration again = rgbdhand::CalibrationFromYaml(rgbdhand::CalibrationToYaml(calibration), "round trip");
  if (again.depth.size() != calibration.depth.size() || again.color.size() != calibration.color.size()) __builtin_trap();
  return 0;
}
