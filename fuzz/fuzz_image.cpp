// libFuzzer target: depth and colour image files (ReadDepthImage / ReadColorImage, image_io.h).
//
// Input: one selector byte, then the file's bytes.
//   selector bits 0-1: 0 = ReadDepthImage, 1 = ReadColorImage, 2/3 = both.
//   selector bits 2-4: the file's extension (.png .tif .pgm .ppm .jpg .bmp .tiff .PNG).

#include <array>

#include "fuzz_common.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"

namespace {
constexpr std::array<const char*, 8> kExtensions = {".png", ".tif", ".pgm", ".ppm", ".jpg", ".bmp", ".tiff", ".PNG"};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t selector = data[0];
  const std::filesystem::path file = rgbdhand::fuzz::WorkDir() / (std::string("image") + kExtensions[(selector >> 2) & 7]);
  rgbdhand::fuzz::WriteBytes(file, data + 1, size - 1);
  const int mode = selector & 3;
  if (mode == 0 || mode >= 2) {
    try {
      const cv::Mat depth = rgbdhand::ReadDepthImage(file);
      if (depth.empty() || depth.type() != CV_16UC1) __builtin_trap();  // contract: CV_16UC1, non-empty
    } catch (const rgbdhand::Error&) {
    }
  }
  if (mode >= 1) {
    try {
      const cv::Mat color = rgbdhand::ReadColorImage(file);
      if (color.empty() || color.type() != CV_8UC3) __builtin_trap();  // contract: CV_8UC3, non-empty
    } catch (const rgbdhand::Error&) {
    }
  }
  return 0;
}
