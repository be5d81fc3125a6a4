#pragma once

// Private bridge between rosbag_source.cpp (C++20, the FrameSource) and rosbag_impl.cpp (C++17,
// because ROS 1 message headers do not compile as C++20). Only C++17 headers may be included here.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "rgbdhand/camera.h"
#include "rgbdhand/frame.h"

namespace rgbdhand::internal {

inline constexpr const char* kNoBagSupport =
    "this build has no ROS bag support; install librosbag-storage-dev libsensor-msgs-dev and rebuild";

/// The fields of rgbdhand::BagOptions (see frame_source.h for their meaning).
struct BagReadOptions {
  std::string depth_topic;
  std::string color_topic;
  std::string info_topic;
  std::string calibration;
  int64_t max_drift_us = 20000;
};

/// The FrameSource contract without the base class (see frame_source.h).
class BagReader {
 public:
  virtual ~BagReader() = default;
  virtual std::string Describe() const = 0;
  virtual int SizeHint() const = 0;
  virtual const RgbdCalibration& calibration() const = 0;
  virtual std::optional<RgbdFrame> Next() = 0;
  std::vector<std::string> TakeWarnings() { return std::exchange(warnings_, {}); }

 protected:
  void Warn(std::string message) { warnings_.push_back(std::move(message)); }

 private:
  std::vector<std::string> warnings_;
};

/// A compressed image (PNG, JPEG, ...) decoded to 8-bit BGR through DecodeImage (image_io.h), so its
/// header is checked against the size limits first. Defined in rosbag_source.cpp (C++20).
/// \throws IoError.
cv::Mat DecodeCompressedBgr(const uint8_t* data, size_t size, const std::string& where);

/// Defined only when RGBDHAND_HAVE_ROSBAG. \throws IoError.
std::unique_ptr<BagReader> OpenBagReader(const std::filesystem::path& path, const BagReadOptions& options);

}  // namespace rgbdhand::internal
