// libFuzzer target: TUM-layout recordings (RecordingReader::Open on a folder with depth.txt).
//
// Input: one flags byte, then the files, separated by fuzz::kSeparator, in this order:
//   depth.txt, rgb.txt (flags bit 0), calibration.yml (bit 1), groundtruth.jsonl (bit 2).
// The folder also holds the fixture images of fixtures.h, which the lists can name
// (depth/000000.png, rgb/000001.png, depth/vga.png, ...). Bit 3 sets --calibration to the file
// instead of the recording's own calibration.yml. Open, then Read() up to 8 frames and parse
// their ground truth.

#include <algorithm>

#include "fixtures.h"
#include "fuzz_common.h"
#include "rgbdhand/error.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/recording.h"

namespace fs = std::filesystem;

namespace {

const fs::path& RecordingDir() {
  static const fs::path dir = [] {
    const fs::path d = rgbdhand::fuzz::WorkDir() / "tum";
    rgbdhand::fuzz::WriteTumFixtures(d);
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t flags = data[0];
  const fs::path& dir = RecordingDir();
  const std::vector<std::string_view> parts = rgbdhand::fuzz::Split(rgbdhand::fuzz::AsText(data + 1, size - 1), 4);
  size_t next = 0;
  const auto place = [&](const char* name, bool present) {
    if (present && next < parts.size()) {
      rgbdhand::fuzz::WriteBytes(dir / name, parts[next++]);
    } else {
      rgbdhand::fuzz::Remove(dir / name);
    }
  };
  place("depth.txt", true);
  place("rgb.txt", flags & 1);
  const bool calibration_option = flags & 8;
  place(calibration_option ? "calibration.option.yml" : "calibration.yml", flags & 2);
  if (calibration_option) rgbdhand::fuzz::Remove(dir / "calibration.yml");
  place("groundtruth.jsonl", flags & 4);

  rgbdhand::RecordingOptions options;
  if (calibration_option && (flags & 2)) options.calibration = (dir / "calibration.option.yml").string();
  if (flags & 16) options.max_drift_us = 0;
  try {
    const rgbdhand::RecordingReader reader = rgbdhand::RecordingReader::Open(dir, options);
    const int n = std::min(reader.size(), 8);
    for (int i = 0; i < n; ++i) {
      try {
        const rgbdhand::RgbdFrame frame = reader.Read(i);
        if (frame.depth.type() != CV_16UC1 || frame.depth.size() != frame.calibration.depth.size()) __builtin_trap();
        if (frame.has_color() && frame.color.size() != frame.calibration.color.size()) __builtin_trap();
      } catch (const rgbdhand::Error&) {
      }
      if (const std::optional<std::string> gt = reader.GroundTruth(i)) {
        try {
          (void)rgbdhand::GroundTruthFromJson(*gt);
        } catch (const rgbdhand::Error&) {
        }
      }
    }
  } catch (const rgbdhand::Error&) {
  }
  return 0;
}
