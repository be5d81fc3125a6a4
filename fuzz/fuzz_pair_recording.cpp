// libFuzzer target: folders of PNG pairs (RecordingReader::Open on a folder without depth.txt,
// and on a single depth file with its colour partner).
//
// Input: one flags byte, then up to three files separated by fuzz::kSeparator: the depth image,
// the colour image, and (flags bit 4) a calibration.yml.
//   flags bits 0-1: layout. 0 = depth/17.png + color/17.png, 1 = depth/ + rgb/,
//                   2 = 17_depth.png + 17_color.png, 3 = a single pair (depth file + color_path).
//   flags bit 2:    add a second, valid fixture pair (stem 2), so that sizes must agree.
//   flags bit 3:    add a depth image without a colour partner (stem 99, an unpaired frame).
//   flags bits 5-6: extension of the fuzzed files: .png .tif .pgm .jpg.

#include <algorithm>
#include <array>

#include "fixtures.h"
#include "fuzz_common.h"
#include "rgbdhand/error.h"
#include "rgbdhand/recording.h"

namespace fs = std::filesystem;

namespace {
constexpr std::array<const char*, 4> kExtensions = {".png", ".tif", ".pgm", ".jpg"};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t flags = data[0];
  const std::vector<std::string_view> parts = rgbdhand::fuzz::Split(rgbdhand::fuzz::AsText(data + 1, size - 1), 3);
  const std::string ext = kExtensions[(flags >> 5) & 3];
  const fs::path dir = rgbdhand::fuzz::WorkDir() / "pairs";
  rgbdhand::fuzz::Remove(dir);
  fs::create_directories(dir);

  const int layout = flags & 3;
  fs::path depth_file, color_file;
  const auto name = [&](const std::string& stem, bool depth, const std::string& extension) -> fs::path {
    switch (layout) {
      case 0: return dir / (depth ? "depth" : "color") / (stem + extension);
      case 1: return dir / (depth ? "depth" : "rgb") / (stem + extension);
      default: return dir / (stem + (depth ? "_depth" : "_color") + extension);
    }
  };
  depth_file = name("17", true, ext);
  color_file = name("17", false, ext);
  rgbdhand::fuzz::WriteBytes(depth_file, parts[0]);
  if (parts.size() > 1) rgbdhand::fuzz::WriteBytes(color_file, parts[1]);
  if (parts.size() > 2 && (flags & 16)) rgbdhand::fuzz::WriteBytes(dir / "calibration.yml", parts[2]);
  if (layout != 3) {
    for (const bool depth : {true, false}) fs::create_directories(name("2", depth, ".png").parent_path());
    if (flags & 4) {
      rgbdhand::WriteImage(name("2", true, ".png"), rgbdhand::fuzz::FixtureDepth(2));
      rgbdhand::WriteImage(name("2", false, ".png"), rgbdhand::fuzz::FixtureColor(2));
    }
    if (flags & 8) rgbdhand::WriteImage(name("99", true, ".png"), rgbdhand::fuzz::FixtureDepth(3));
  }

  rgbdhand::RecordingOptions options;
  fs::path input = dir;
  if (layout == 3) {
    input = depth_file;
    if (parts.size() > 1) options.color_path = color_file;
  }
  try {
    const rgbdhand::RecordingReader reader = rgbdhand::RecordingReader::Open(input, options);
    for (int i = 0; i < std::min(reader.size(), 4); ++i) {
      try {
        const rgbdhand::RgbdFrame frame = reader.Read(i);
        if (frame.depth.type() != CV_16UC1 || frame.depth.size() != frame.calibration.depth.size()) __builtin_trap();
        if (frame.has_color() && (frame.color.type() != CV_8UC3 || frame.color.size() != frame.calibration.color.size())) {
          __builtin_trap();
        }
      } catch (const rgbdhand::Error&) {
      }
    }
  } catch (const rgbdhand::Error&) {
  }
  return 0;
}
