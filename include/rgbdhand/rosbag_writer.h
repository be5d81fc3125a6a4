#pragma once

/// \file rosbag_writer.h  (target rgbdhand::io, optional component RGBDHAND_HAVE_ROSBAG)
/// Writes RgbdFrames as a ROS 1 bag (sensor_msgs/Image, CompressedImage, CameraInfo), the
/// counterpart of OpenBagSource(). Used by the tests, and handy for handing recordings to ROS tools.
/// (C++17-clean on purpose: the implementation is compiled as C++17, see src/io/rosbag_impl.cpp.)

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "rgbdhand/frame.h"

namespace rgbdhand {

enum class BagDepthEncoding {
  k16UC1,  ///< uint16 millimetres (the openni/freenect ROS drivers' "image_raw").
  k32FC1,  ///< float metres, 0 written as NaN (the drivers' "image" / registered depth).
};

enum class BagColorEncoding {
  kBgr8,   ///< sensor_msgs/Image "bgr8".
  kRgb8,   ///< sensor_msgs/Image "rgb8".
  kJpeg,   ///< sensor_msgs/CompressedImage, format "bgr8; jpeg compressed bgr8".
  kPng,    ///< sensor_msgs/CompressedImage, format "bgr8; png compressed bgr8".
};

struct BagWriterOptions {
  std::string depth_topic = "/camera/depth/image_raw";
  std::string depth_info_topic = "/camera/depth/camera_info";  ///< Empty: no depth CameraInfo.
  std::string color_topic = "/camera/rgb/image_raw";           ///< Empty: no colour even if frames have it.
  std::string color_info_topic = "/camera/rgb/camera_info";    ///< Empty: no colour CameraInfo.
  BagDepthEncoding depth_encoding = BagDepthEncoding::k16UC1;
  BagColorEncoding color_encoding = BagColorEncoding::kBgr8;
  std::string depth_frame_id = "camera_depth_optical_frame";
  std::string color_frame_id = "camera_rgb_optical_frame";
  bool lz4 = false;     ///< LZ4-compressed chunks instead of uncompressed ones.
  bool append = false;  ///< Add the topics to an existing bag instead of replacing it.
};

/// Writes every frame: depth (in millimetres or metres by depth_encoding, converted from the frame's
/// depth_unit_m), colour when the frame has it, and CameraInfo for each (from frame.calibration).
/// Header stamps and bag times are the frames' timestamp_us / color_timestamp_us (a timestamp of 0
/// or below is written as 1 µs after the epoch, since ROS treats time 0 as "unset").
/// \throws InvalidArgument (depth not CV_16UC1, colour not CV_8UC3), IoError (cannot write the file,
///         or this build has no ROS bag support; see BagSupportAvailable()).
void WriteBag(const std::filesystem::path& path, const std::vector<RgbdFrame>& frames,
              const BagWriterOptions& options = {});

}  // namespace rgbdhand
