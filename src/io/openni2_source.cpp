// OpenNI2 cameras (PrimeSense, Asus Xtion) and `.oni` playback: OpenCameraSource with
// CameraKind::kOpenNI2. Deliberately thin: depth PIXEL_FORMAT_DEPTH_1_MM plus RGB888 colour,
// hardware registration off, every wait bounded by CameraOptions::timeout_s. Untested with real
// frames (no device or real .oni here; see docs/inputs.md).

#include <chrono>
#include <cmath>
#include <system_error>

#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "rgbdhand/calibration_io.h"
#include "rgbdhand/error.h"
#include "rgbdhand/frame_source.h"

#if RGBDHAND_HAVE_OPENNI2
#include <OpenNI.h>
#endif

namespace rgbdhand::internal {

bool OpenNI2Available();
std::unique_ptr<FrameSource> OpenOpenNI2Source(const CameraOptions& options);

#if !RGBDHAND_HAVE_OPENNI2

bool OpenNI2Available() { return false; }

std::unique_ptr<FrameSource> OpenOpenNI2Source(const CameraOptions&) {
  throw IoError("OpenNI2: this build has no OpenNI2 support; install libopenni2-dev and rebuild");
}

#else

namespace {

constexpr int kPreferredWidth = 640;
constexpr int kPreferredHeight = 480;

std::string Extended() {
  const std::string e = openni::OpenNI::getExtendedError();
  return e.empty() ? "" : " (" + e + ")";
}

bool EndsWithOni(const std::string& s) {
  return s.size() > 4 && (s.compare(s.size() - 4, 4, ".oni") == 0 || s.compare(s.size() - 4, 4, ".ONI") == 0);
}

/// The mode of `stream` with `format`, preferring 640x480 and then the highest frame rate.
std::optional<openni::VideoMode> FindMode(const openni::VideoStream& stream, openni::PixelFormat format) {
  const openni::Array<openni::VideoMode>& modes = stream.getSensorInfo().getSupportedVideoModes();
  std::optional<openni::VideoMode> best;
  const auto score = [](const openni::VideoMode& m) {
    return (m.getResolutionX() == kPreferredWidth && m.getResolutionY() == kPreferredHeight ? 1000 : 0) + m.getFps();
  };
  for (int i = 0; i < modes.getSize(); ++i) {
    if (modes[i].getPixelFormat() != format) continue;
    if (!best || score(modes[i]) > score(*best)) best = modes[i];
  }
  return best;
}

/// Pinhole intrinsics from a stream's field of view, principal point at the centre.
CameraIntrinsics IntrinsicsFromFov(const openni::VideoStream& stream, int width, int height) {
  CameraIntrinsics k;
  k.width = width;
  k.height = height;
  k.fx = width / 2.0 / std::tan(stream.getHorizontalFieldOfView() / 2.0);
  k.fy = height / 2.0 / std::tan(stream.getVerticalFieldOfView() / 2.0);
  k.cx = (width - 1) / 2.0;
  k.cy = (height - 1) / 2.0;
  return k;
}

class OpenNI2Source final : public FrameSource {
 public:
  explicit OpenNI2Source(const CameraOptions& options) : options_(options) {
    const bool file = EndsWithOni(options.uri);
    std::error_code ec;
    if (file && !std::filesystem::is_regular_file(options.uri, ec)) {
      throw IoError("OpenNI2 recording " + options.uri + " does not exist");
    }
    if (openni::OpenNI::initialize() != openni::STATUS_OK) {
      throw IoError("OpenNI2: cannot initialise" + Extended());
    }
    initialised_ = true;
    if (!file && options.uri.empty()) {
      openni::Array<openni::DeviceInfo> devices;
      openni::OpenNI::enumerateDevices(&devices);
      if (devices.getSize() == 0) {
        Shutdown();
        throw IoError("no OpenNI2 device found (OpenNI2 sees 0 devices); is a PrimeSense / Asus Xtion camera "
                      "plugged in? (A Kinect v1 goes through --camera kinect1.)");
      }
    }
    if (device_.open(options.uri.empty() ? openni::ANY_DEVICE : options.uri.c_str()) != openni::STATUS_OK) {
      const std::string what = Extended();
      Shutdown();
      throw IoError("OpenNI2: cannot open " + (options.uri.empty() ? std::string("the device") : options.uri) + what);
    }
    if (depth_.create(device_, openni::SENSOR_DEPTH) != openni::STATUS_OK) {
      const std::string what = Extended();
      Shutdown();
      throw IoError("OpenNI2: " + Name() + " has no depth stream" + what);
    }
    if (!file) {
      if (const auto mode = FindMode(depth_, openni::PIXEL_FORMAT_DEPTH_1_MM)) {
        depth_.setVideoMode(*mode);
      } else {
        Shutdown();
        throw IoError("OpenNI2: " + Name() + " offers no millimetre depth mode (PIXEL_FORMAT_DEPTH_1_MM)");
      }
    }
    if (device_.hasSensor(openni::SENSOR_COLOR) && color_.create(device_, openni::SENSOR_COLOR) == openni::STATUS_OK) {
      has_color_ = true;
      if (!file) {
        if (const auto mode = FindMode(color_, openni::PIXEL_FORMAT_RGB888)) color_.setVideoMode(*mode);
      }
    }
    if (device_.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_OFF)) {
      device_.setImageRegistrationMode(openni::IMAGE_REGISTRATION_OFF);
    }
    if (openni::PlaybackControl* playback = device_.getPlaybackControl()) {
      playback->setRepeatEnabled(false);
      recorded_frames_ = playback->getNumberOfFrames(depth_);
    }
    if (depth_.start() != openni::STATUS_OK || (has_color_ && color_.start() != openni::STATUS_OK)) {
      const std::string what = Extended();
      Shutdown();
      throw IoError("OpenNI2: cannot start the streams of " + Name() + what);
    }
    const openni::VideoMode dm = depth_.getVideoMode();
    if (dm.getPixelFormat() != openni::PIXEL_FORMAT_DEPTH_1_MM) {
      Shutdown();
      throw IoError("OpenNI2: " + Name() + " gives depth in pixel format " + std::to_string(int(dm.getPixelFormat())) +
                    "; only PIXEL_FORMAT_DEPTH_1_MM is read");
    }
    if (!options.calibration.empty()) {
      calibration_ = ResolveCalibration(options.calibration);
    } else {
      calibration_.name = "OpenNI2 field of view";
      calibration_.depth = IntrinsicsFromFov(depth_, dm.getResolutionX(), dm.getResolutionY());
      calibration_.color = has_color_ ? IntrinsicsFromFov(color_, color_.getVideoMode().getResolutionX(),
                                                          color_.getVideoMode().getResolutionY())
                                      : calibration_.depth;
      calibration_.depth_unit_m = 0.001;
      Warn("OpenNI2: calibration from the streams' fields of view, identity depth-to-colour extrinsics; pass "
           "--calibration for a measured one");
    }
  }
  ~OpenNI2Source() override { Shutdown(); }
  OpenNI2Source(const OpenNI2Source&) = delete;
  OpenNI2Source& operator=(const OpenNI2Source&) = delete;

  std::string Describe() const override { return "OpenNI2 " + Name() + (has_color_ ? "" : " (depth only)"); }
  int SizeHint() const override { return recorded_frames_ > 0 ? recorded_frames_ : -1; }
  const RgbdCalibration& calibration() const override { return calibration_; }
  bool live() const override { return recorded_frames_ <= 0; }

  std::optional<RgbdFrame> Next() override {
    if (options_.max_frames >= 0 && frames_ >= options_.max_frames) return std::nullopt;
    if (recorded_frames_ > 0 && frames_ >= recorded_frames_) return std::nullopt;
    using Clock = std::chrono::steady_clock;
    const auto deadline = Clock::now() + std::chrono::duration<double>(options_.timeout_s);
    bool have_depth = false, have_color = !has_color_;
    RgbdFrame f;
    while (!(have_depth && have_color)) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      openni::VideoStream* streams[2] = {&depth_, &color_};
      int ready = -1;
      if (left <= 0 || openni::OpenNI::waitForAnyStream(streams, has_color_ ? 2 : 1, &ready, int(left)) != openni::STATUS_OK) {
        if (recorded_frames_ > 0 && frames_ > 0) return std::nullopt;  // end of the recording
        throw IoError("OpenNI2: no " + std::string(have_depth ? "colour" : "depth") + " frame from " + Name() + " for " +
                      std::to_string(options_.timeout_s) + " s" + Extended());
      }
      openni::VideoFrameRef frame;
      if (streams[ready]->readFrame(&frame) != openni::STATUS_OK || !frame.isValid()) {
        throw IoError("OpenNI2: cannot read a frame from " + Name() + Extended());
      }
      const cv::Mat view(frame.getHeight(), frame.getWidth(), ready == 0 ? CV_16UC1 : CV_8UC3,
                         const_cast<void*>(frame.getData()), size_t(frame.getStrideInBytes()));
      if (ready == 0) {
        f.depth = view.clone();
        f.timestamp_us = int64_t(frame.getTimestamp());
        have_depth = true;
      } else {
        cv::cvtColor(view, f.color, cv::COLOR_RGB2BGR);
        f.color_timestamp_us = int64_t(frame.getTimestamp());
        have_color = true;
      }
    }
    if (f.depth.size() != calibration_.depth.size()) {
      throw IoError("OpenNI2: frame " + std::to_string(frames_) + " of " + Name() + " has depth " +
                    SizeString(f.depth.size()) + ", expected " + SizeString(calibration_.depth.size()));
    }
    f.index = frames_++;
    f.calibration = calibration_;
    f.depth_unit_m = calibration_.depth_unit_m;
    return f;
  }

 private:
  std::string Name() const { return options_.uri.empty() ? std::string("device") : options_.uri; }

  void Shutdown() {
    depth_.stop();
    color_.stop();
    depth_.destroy();
    color_.destroy();
    device_.close();
    if (initialised_) openni::OpenNI::shutdown();
    initialised_ = false;
  }

  CameraOptions options_;
  RgbdCalibration calibration_;
  openni::Device device_;
  openni::VideoStream depth_, color_;
  bool initialised_ = false;
  bool has_color_ = false;
  int recorded_frames_ = -1;
  int frames_ = 0;
};

}  // namespace

bool OpenNI2Available() { return true; }

std::unique_ptr<FrameSource> OpenOpenNI2Source(const CameraOptions& options) {
  return std::make_unique<OpenNI2Source>(options);
}

#endif  // RGBDHAND_HAVE_OPENNI2

}  // namespace rgbdhand::internal
