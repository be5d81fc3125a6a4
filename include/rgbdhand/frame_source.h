#pragma once

/// \file frame_source.h  (target rgbdhand::io)
/// Where `rgbdhand run` gets frames from: a recording folder, a ROS 1 bag, an OpenNI2 `.oni` file or a
/// live camera, behind one interface.
///
/// Contract for every source:
///  - Next() returns frames in capture order with index 0, 1, 2, ... (the position in the source);
///    std::nullopt at the end of a recording (never for a live camera unless it is unplugged).
///  - A fault part-way (a truncated bag, a file that cannot be decoded) throws IoError from Next(); every
///    frame returned before stays valid, so callers keep their results up to the fault.
///  - A frame without depth is never returned: it is skipped with a warning (see TakeWarnings()).
///    Colour may be missing (frame.color empty); a source never pads it.
///  - Frames whose depth size differs from calibration().depth.size are refused with IoError naming
///    the frame, since every later stage relies on one size.
///  - Timestamps are the source's own; they may repeat or decrease (the pipeline checks and warns).

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rgbdhand/camera.h"
#include "rgbdhand/frame.h"
#include "rgbdhand/recording.h"

namespace rgbdhand {

class FrameSource {
 public:
  virtual ~FrameSource() = default;

  /// One line for logs: "TUM recording /data/seq (300 frames)", "ROS bag x.bag: /camera/depth ...".
  virtual std::string Describe() const = 0;
  /// Frames the source will deliver, or -1 when unknown (live cameras, streams).
  virtual int SizeHint() const { return -1; }
  /// Calibration of the frames (intrinsics, extrinsics, depth unit). Valid after construction.
  virtual const RgbdCalibration& calibration() const = 0;
  /// True for live devices (no end, frames dropped when the consumer is slow).
  virtual bool live() const { return false; }

  /// The next frame, or std::nullopt at the end. \throws IoError on a fault (see the file comment).
  virtual std::optional<RgbdFrame> Next() = 0;

  /// Random access for sources that have it (recording folders): frames can then be decoded on
  /// several threads. Default: not supported.
  virtual bool random_access() const { return false; }
  /// Frame `index` (0 <= index < SizeHint()); only when random_access(). \throws IoError.
  virtual RgbdFrame Read(int index) const;

  /// Warnings collected since the last call (skipped frames, guessed topics, ...), each one line.
  std::vector<std::string> TakeWarnings();

 protected:
  void Warn(std::string message) { warnings_.push_back(std::move(message)); }

 private:
  std::vector<std::string> warnings_;
};

/// A recording folder (any layout RecordingReader reads) as a source; random access.
std::unique_ptr<FrameSource> OpenRecordingSource(const std::filesystem::path& path,
                                                 const RecordingOptions& options = {});

// ---- ROS 1 bags (optional component: RGBDHAND_HAVE_ROSBAG) -----------------------------------

struct BagOptions {
  std::string depth_topic;   ///< Empty: the only sensor_msgs/Image topic with a depth encoding.
  std::string color_topic;   ///< Empty: the only Image/CompressedImage topic with a colour encoding;
                             ///< "none" for depth only.
  std::string info_topic;    ///< Empty: the CameraInfo topic beside the depth topic, if any.
  std::string calibration;   ///< Preset or file; overrides CameraInfo. Empty: CameraInfo, else preset by size.
  int64_t max_drift_us = 20000;  ///< Colour/depth pairing tolerance (nearest timestamp).
};

/// True when this build can read bags.
bool BagSupportAvailable();
/// Opens a ROS 1 bag. Encodings: depth 16UC1 / mono16 (millimetres) and 32FC1 (metres); colour
/// bgr8, rgb8, bgra8, rgba8, mono8, and CompressedImage (jpeg/png). \throws IoError (unreadable bag,
/// no depth topic, ambiguous topics: the message lists them and the flag to choose),
/// UnsupportedError-like IoError when the build has no bag support.
std::unique_ptr<FrameSource> OpenBagSource(const std::filesystem::path& path, const BagOptions& options = {});

// ---- Live cameras (optional components: RGBDHAND_HAVE_FREENECT, RGBDHAND_HAVE_OPENNI2) ----------

enum class CameraKind { kKinect1, kOpenNI2 };

struct CameraOptions {
  CameraKind kind = CameraKind::kKinect1;
  int device_index = 0;
  std::string uri;            ///< OpenNI2: device URI or a `.oni` file; empty = any device.
  std::string calibration;    ///< Preset or file; empty = the device's defaults.
  int max_frames = -1;        ///< Stop after this many frames (-1: until interrupted or replay ends).
  double timeout_s = 5;       ///< No frame for this long: IoError.
};

bool CameraSupportAvailable(CameraKind kind);
/// Opens a device. \throws IoError with a clear message when no device is attached, the build lacks
/// the driver, or the device refuses to start.
std::unique_ptr<FrameSource> OpenCameraSource(const CameraOptions& options);

}  // namespace rgbdhand
