// libFuzzer target: training manifests (ReadSkinManifest, skin_io.h; ReadGestureManifest,
// gesture_manifest.h), then the readers of the entries they list (ReadSkinExample,
// ReadGestureFrame, ReadGestureCrop) for up to 4 entries.
//
// Input: one selector byte (bit 0: 0 = skin manifest, 1 = gesture manifest), then the CSV. The
// manifest's folder holds fixture images it can name: color.png (8x6 BGR), mask.png (8-bit),
// mask_big.png (16x12 8-bit), depth.png (16-bit), depth8.png (8-bit relative depth), crop.png.

#include <algorithm>

#include "fixtures.h"
#include "fuzz_common.h"
#include "rgbdhand/error.h"
#include "rgbdhand/gesture_manifest.h"
#include "rgbdhand/skin_io.h"

namespace fs = std::filesystem;

namespace {

const fs::path& ManifestDir() {
  static const fs::path dir = [] {
    const fs::path d = rgbdhand::fuzz::WorkDir() / "manifest";
    fs::create_directories(d);
    rgbdhand::WriteImage(d / "color.png", rgbdhand::fuzz::FixtureColor(0, 8, 6));
    rgbdhand::WriteImage(d / "mask.png", cv::Mat(6, 8, CV_8UC1, cv::Scalar(255)));
    rgbdhand::WriteImage(d / "mask_big.png", cv::Mat(12, 16, CV_8UC1, cv::Scalar(0)));
    rgbdhand::WriteImage(d / "depth.png", rgbdhand::fuzz::FixtureDepth(0, 8, 6));
    rgbdhand::WriteImage(d / "depth8.png", cv::Mat(6, 8, CV_8UC1, cv::Scalar(200)));
    cv::Mat crop(6, 8, CV_8UC1, cv::Scalar(0));
    crop(cv::Rect(2, 1, 4, 4)).setTo(255);
    rgbdhand::WriteImage(d / "crop.png", crop);
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const fs::path manifest = ManifestDir() / "manifest.csv";
  rgbdhand::fuzz::WriteBytes(manifest, data + 1, size - 1);
  if ((data[0] & 1) == 0) {
    std::vector<rgbdhand::SkinManifestEntry> entries;
    try {
      entries = rgbdhand::ReadSkinManifest(manifest);
    } catch (const rgbdhand::Error&) {
      return 0;
    }
    for (size_t i = 0; i < std::min<size_t>(entries.size(), 4); ++i) {
      try {
        const rgbdhand::SkinTrainingImage ex = rgbdhand::ReadSkinExample(entries[i]);
        if (ex.bgr.type() != CV_8UC3 || ex.mask.type() != CV_8UC1 || ex.bgr.size() != ex.mask.size()) __builtin_trap();
      } catch (const rgbdhand::Error&) {
      }
    }
  } else {
    std::vector<rgbdhand::GestureSample> samples;
    try {
      samples = rgbdhand::ReadGestureManifest(manifest);
    } catch (const rgbdhand::Error&) {
      return 0;
    }
    for (size_t i = 0; i < std::min<size_t>(samples.size(), 4); ++i) {
      try {
        const rgbdhand::RgbdFrame frame = rgbdhand::ReadGestureFrame(samples[i]);
        if (frame.depth.type() != CV_16UC1) __builtin_trap();
      } catch (const rgbdhand::Error&) {
      }
      try {
        const cv::Mat crop = rgbdhand::ReadGestureCrop(samples[i]);
        if (crop.type() != CV_8UC1) __builtin_trap();
      } catch (const rgbdhand::Error&) {
      }
    }
  }
  return 0;
}
