#pragma once

// Small valid images that the recording targets' fuzzed lists and folders can name. Written once
// per process with the project's own writer (WriteImage), and also by make_seeds.cpp.

#include <filesystem>

#include <opencv2/core.hpp>

#include "rgbdhand/image_io.h"

namespace rgbdhand::fuzz {

/// Side of the fixture frames (the seed recordings use a generic calibration of this size).
inline constexpr int kFixtureCols = 16;
inline constexpr int kFixtureRows = 12;

inline cv::Mat FixtureDepth(int seed, int cols = kFixtureCols, int rows = kFixtureRows) {
  cv::Mat d(rows, cols, CV_16UC1);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) d.at<uint16_t>(r, c) = static_cast<uint16_t>(((r * 7 + c * 3 + seed) % 5) ? 800 + 10 * r + c : 0);
  }
  return d;
}

inline cv::Mat FixtureColor(int seed, int cols = kFixtureCols, int rows = kFixtureRows) {
  cv::Mat m(rows, cols, CV_8UC3);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      m.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<uint8_t>(40 + r * 9 + seed), static_cast<uint8_t>(90 + c * 7), static_cast<uint8_t>(160 + seed * 30));
    }
  }
  return m;
}

/// TUM-style fixture folder: depth/000000.png .. 000001.png and rgb/000000.png .. 000001.png at
/// the fixture size (what RecordingWriter names its first two frames), plus odd ones out:
/// depth/vga.png (640x480, a preset size), depth/small.png (8x6), depth/grey8.png (8-bit),
/// rgb/small.png (8x6) and rgb/depth16.png (16-bit).
inline void WriteTumFixtures(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir / "depth");
  std::filesystem::create_directories(dir / "rgb");
  for (int i = 0; i < 2; ++i) {
    const std::string name = i == 0 ? "000000.png" : "000001.png";
    WriteImage(dir / "depth" / name, FixtureDepth(i));
    WriteImage(dir / "rgb" / name, FixtureColor(i));
  }
  WriteImage(dir / "depth" / "vga.png", FixtureDepth(0, 640, 480));
  WriteImage(dir / "depth" / "small.png", FixtureDepth(0, 8, 6));
  cv::Mat grey(kFixtureRows, kFixtureCols, CV_8UC1, cv::Scalar(7));
  WriteImage(dir / "depth" / "grey8.png", grey);
  WriteImage(dir / "rgb" / "small.png", FixtureColor(0, 8, 6));
  WriteImage(dir / "rgb" / "depth16.png", FixtureDepth(1));
}

}  // namespace rgbdhand::fuzz
