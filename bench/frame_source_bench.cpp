// Reading a ROS bag: time per frame (deserialise + decode + pair) at Kinect v1 size, 640x480
// depth and colour, for 16UC1 + bgr8, 32FC1 + bgr8 and 16UC1 + JPEG colour. One core.

#include <filesystem>
#include <string>

#include <benchmark/benchmark.h>

#include "rgbdhand/frame_source.h"
#include "rgbdhand/rosbag_writer.h"
#include "support/synthetic.h"

namespace rgbdhand {
namespace {

namespace fs = std::filesystem;
constexpr int kFrames = 30;

/// Writes the benchmark bag once per variant into the temp dir and returns its path.
fs::path BenchBag(const std::string& name, const BagWriterOptions& options) {
  const fs::path path = fs::temp_directory_path() / ("rgbdhand_bench_" + name + ".bag");
  std::vector<RgbdFrame> frames;
  const RgbdCalibration c = PresetCalibration(CameraPreset::kKinectV1);
  for (int i = 0; i < kFrames; ++i) {
    RgbdFrame f;
    f.depth = test::BoxOnPlaneDepth({640, 480}, {200 + i, 150, 160, 140}, 0.8, 1.9, 0.001);
    f.color = test::CoordinateColor({640, 480});
    f.timestamp_us = f.color_timestamp_us = 1'000'000 + int64_t(i) * 33'333;
    f.calibration = c;
    frames.push_back(f);
  }
  WriteBag(path, frames, options);
  return path;
}

void ReadBag(benchmark::State& state, const std::string& name, const BagWriterOptions& options) {
  if (!BagSupportAvailable()) {
    state.SkipWithError("built without ROS bag support");
    return;
  }
  const fs::path path = BenchBag(name, options);
  for (auto _ : state) {
    auto source = OpenBagSource(path);
    int n = 0;
    while (auto f = source->Next()) {
      benchmark::DoNotOptimize(f->depth.data);
      ++n;
    }
    if (n != kFrames) state.SkipWithError("wrong frame count");
  }
  state.SetItemsProcessed(state.iterations() * kFrames);
  std::error_code ec;
  fs::remove(path, ec);
}

void BM_BagRead_16UC1_Bgr8(benchmark::State& state) { ReadBag(state, "16u", {}); }
BENCHMARK(BM_BagRead_16UC1_Bgr8)->Unit(benchmark::kMillisecond);

void BM_BagRead_32FC1_Bgr8(benchmark::State& state) {
  ReadBag(state, "32f", {.depth_encoding = BagDepthEncoding::k32FC1});
}
BENCHMARK(BM_BagRead_32FC1_Bgr8)->Unit(benchmark::kMillisecond);

void BM_BagRead_16UC1_Jpeg(benchmark::State& state) {
  ReadBag(state, "jpg", {.color_topic = "/camera/rgb/image_raw/compressed", .color_encoding = BagColorEncoding::kJpeg});
}
BENCHMARK(BM_BagRead_16UC1_Jpeg)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rgbdhand
