// Kinect v1 through libfreenect (OpenCameraSource with CameraKind::kKinect1), fakenect replays
// (WriteFakenectReplay), and OpenCameraSource's dispatch.
//
// Capture uses libfreenect's callback API on the caller's thread: Next() pumps
// freenect_process_events_timeout() until a depth frame and a colour frame have both arrived since
// the previous frame, or the timeout passes. Depth is 11-bit raw disparity at 640x480, turned into
// millimetres by KinectRawDisparityToDepth() (kinect.h); colour is RGB at 640x480.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <fstream>
#include <system_error>

#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "rgbdhand/calibration_io.h"
#include "rgbdhand/error.h"
#include "rgbdhand/fakenect.h"
#include "rgbdhand/frame_source.h"
#include "rgbdhand/kinect.h"

#if RGBDHAND_HAVE_FREENECT
#include <sys/time.h>

#include <libfreenect.h>
#endif

namespace rgbdhand {

namespace fs = std::filesystem;

namespace internal {
// Defined in openni2_source.cpp.
std::unique_ptr<FrameSource> OpenOpenNI2Source(const CameraOptions& options);
bool OpenNI2Available();
}  // namespace internal

namespace {

constexpr int kKinectWidth = 640;
constexpr int kKinectHeight = 480;
constexpr uint16_t kNoReading = 2047;

/// Raw disparity -> metres for the raw values with a reading (the leading run where the fit gives a
/// positive depth); increasing with raw.
struct RawDepthTable {
  std::array<double, kNoReading> metres{};
  int valid = 0;
};

const RawDepthTable& RawToMetresTable() {
  static const RawDepthTable table = [] {
    RawDepthTable t;
    while (t.valid < kNoReading && KinectRawDisparityToMetres(t.valid) > 0) {
      t.metres[t.valid] = KinectRawDisparityToMetres(t.valid);
      ++t.valid;
    }
    return t;
  }();
  return table;
}

}  // namespace

uint16_t KinectMetresToRawDisparity(double z_m) {
  if (!(z_m > 0) || !std::isfinite(z_m)) return kNoReading;
  const RawDepthTable& t = RawToMetresTable();
  const double* begin = t.metres.data();
  const double* end = begin + t.valid;
  if (t.valid < 2 || z_m < begin[0] - (begin[1] - begin[0]) / 2) return kNoReading;
  const double* it = std::lower_bound(begin, end, z_m);
  if (it == end) return kNoReading;
  if (it != begin && z_m - *(it - 1) < *it - z_m) --it;
  return uint16_t(it - begin);
}

void WriteFakenectReplay(const fs::path& dir, const std::vector<RgbdFrame>& frames) {
  const cv::Size size(kKinectWidth, kKinectHeight);
  for (const RgbdFrame& f : frames) {
    internal::RequireType(f.depth, CV_16UC1, "WriteFakenectReplay", "frame.depth");
    internal::RequireSize(f.depth, size, "WriteFakenectReplay", "frame.depth", "fakenect (Kinect v1 medium)");
    internal::RequireType(f.color, CV_8UC3, "WriteFakenectReplay", "frame.color");
    internal::RequireSize(f.color, size, "WriteFakenectReplay", "frame.color", "fakenect (Kinect v1 medium)");
    if (!(f.depth_unit_m > 0)) throw InvalidArgument("WriteFakenectReplay: frame.depth_unit_m must be > 0");
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw IoError("WriteFakenectReplay: cannot create " + dir.string() + ": " + ec.message());
  std::string index;
  std::vector<uint8_t> bytes(size_t(kKinectWidth) * kKinectHeight * 3);
  const auto write_file = [&](const std::string& name, const std::string& header, size_t n) {
    std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
    out << header;
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(n));
    if (!out) throw IoError("WriteFakenectReplay: cannot write " + (dir / name).string());
    index += name + "\n";
  };
  for (size_t i = 0; i < frames.size(); ++i) {
    const RgbdFrame& f = frames[i];
    char stem[96];
    std::snprintf(stem, sizeof stem, "%.6f-%u-%06zu", double(f.timestamp_us) / 1e6,
                  unsigned(uint64_t(f.timestamp_us) & 0xffffffffu), i);
    // Depth: little-endian 16-bit raw disparity (fakenect copies the bytes as they are).
    for (int r = 0; r < kKinectHeight; ++r) {
      const uint16_t* d = f.depth.ptr<uint16_t>(r);
      for (int c = 0; c < kKinectWidth; ++c) {
        const uint16_t raw = d[c] == 0 ? kNoReading : KinectMetresToRawDisparity(d[c] * f.depth_unit_m);
        bytes[2 * (size_t(r) * kKinectWidth + c)] = uint8_t(raw & 0xff);
        bytes[2 * (size_t(r) * kKinectWidth + c) + 1] = uint8_t(raw >> 8);
      }
    }
    write_file(std::string("d-") + stem + ".pgm", "P5 640 480 65535\n", size_t(kKinectWidth) * kKinectHeight * 2);
    cv::Mat rgb(size, CV_8UC3, bytes.data());
    cv::cvtColor(f.color, rgb, cv::COLOR_BGR2RGB);
    write_file(std::string("r-") + stem + ".ppm", "P6 640 480 255\n", bytes.size());
  }
  std::ofstream out(dir / "INDEX.txt", std::ios::trunc);
  out << index;
  if (!out) throw IoError("WriteFakenectReplay: cannot write " + (dir / "INDEX.txt").string());
}

#if RGBDHAND_HAVE_FREENECT

namespace {

int64_t NowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

class FreenectSource final : public FrameSource {
 public:
  explicit FreenectSource(const CameraOptions& options) : options_(options) {
    calibration_ = options.calibration.empty() ? PresetCalibration(CameraPreset::kKinectV1)
                                               : ResolveCalibration(options.calibration);
    if (calibration_.depth.size() != cv::Size(kKinectWidth, kKinectHeight)) {
      throw IoError("Kinect v1: calibration '" + options.calibration + "' is for " +
                    internal::SizeString(calibration_.depth.size()) + " depth; the Kinect v1 gives 640x480");
    }
    if (freenect_init(&ctx_, nullptr) < 0 || ctx_ == nullptr) {
      ctx_ = nullptr;
      throw IoError("Kinect v1: libfreenect could not initialise (freenect_init failed; is USB accessible?)");
    }
    freenect_set_log_level(ctx_, FREENECT_LOG_FATAL);
    freenect_select_subdevices(ctx_, FREENECT_DEVICE_CAMERA);
    const int count = freenect_num_devices(ctx_);
    if (count <= 0) {
      Close();
      throw IoError("no Kinect v1 found (libfreenect sees 0 devices); is it plugged in, with its own power "
                    "supply, and may this user open it (udev rules from libfreenect0.5)? Without a camera, "
                    "replay a fakenect folder: see docs/inputs.md");
    }
    if (options.device_index < 0 || options.device_index >= count) {
      Close();
      throw IoError("Kinect v1: --device " + std::to_string(options.device_index) + " does not exist (libfreenect sees " +
                    std::to_string(count) + " device" + (count == 1 ? "" : "s") + ")");
    }
    if (freenect_open_device(ctx_, &dev_, options.device_index) < 0 || dev_ == nullptr) {
      dev_ = nullptr;
      Close();
      throw IoError("Kinect v1 #" + std::to_string(options.device_index) +
                    ": libfreenect cannot open it (is another program using it?)");
    }
    freenect_set_user(dev_, this);
    const freenect_frame_mode depth_mode = freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT);
    const freenect_frame_mode video_mode = freenect_find_video_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_VIDEO_RGB);
    depth_buffer_.create(kKinectHeight, kKinectWidth, CV_16UC1);
    video_buffer_.create(kKinectHeight, kKinectWidth, CV_8UC3);
    latest_depth_.create(kKinectHeight, kKinectWidth, CV_16UC1);
    latest_video_.create(kKinectHeight, kKinectWidth, CV_8UC3);
    if (!depth_mode.is_valid || !video_mode.is_valid || freenect_set_depth_mode(dev_, depth_mode) < 0 ||
        freenect_set_video_mode(dev_, video_mode) < 0 || freenect_set_depth_buffer(dev_, depth_buffer_.data) < 0 ||
        freenect_set_video_buffer(dev_, video_buffer_.data) < 0) {
      Close();
      throw IoError("Kinect v1: the device refused 640x480 11-bit depth / RGB video");
    }
    freenect_set_depth_callback(dev_, &FreenectSource::DepthCallback);
    freenect_set_video_callback(dev_, &FreenectSource::VideoCallback);
    if (freenect_start_depth(dev_) < 0 || freenect_start_video(dev_) < 0) {
      Close();
      throw IoError("Kinect v1: cannot start the depth and video streams");
    }
  }
  ~FreenectSource() override { Close(); }
  FreenectSource(const FreenectSource&) = delete;
  FreenectSource& operator=(const FreenectSource&) = delete;

  std::string Describe() const override {
    return "Kinect v1 #" + std::to_string(options_.device_index) + " (libfreenect, 640x480 depth and colour, " +
           calibration_.name + " calibration)";
  }
  const RgbdCalibration& calibration() const override { return calibration_; }
  bool live() const override { return true; }

  std::optional<RgbdFrame> Next() override {
    if (ended_ || (options_.max_frames >= 0 && frames_ >= options_.max_frames)) return std::nullopt;
    using Clock = std::chrono::steady_clock;
    const auto deadline = Clock::now() + std::chrono::duration<double>(options_.timeout_s);
    have_depth_ = have_video_ = false;
    while (!(have_depth_ && have_video_)) {
      if (Clock::now() > deadline) {
        throw IoError("Kinect v1: no " + std::string(have_depth_ ? "colour" : "depth") + " frame for " +
                      std::to_string(options_.timeout_s) + " s (after " + std::to_string(frames_) + " frames)");
      }
      timeval tv{0, 100'000};
      const int rc = freenect_process_events_timeout(ctx_, &tv);
      if (rc < 0) {
        // libusb's "interrupted" is harmless; anything else means the device (or the replay) is gone.
        if (rc == -10) continue;
        ended_ = true;
        if (frames_ == 0) throw IoError("Kinect v1: libfreenect stopped before the first frame (error " + std::to_string(rc) + ")");
        Warn("Kinect v1: the stream ended after " + std::to_string(frames_) + " frames (device unplugged, or the "
             "fakenect replay finished)");
        return std::nullopt;
      }
    }
    RgbdFrame f;
    f.index = frames_++;
    f.timestamp_us = depth_us_;
    f.color_timestamp_us = video_us_;
    f.calibration = calibration_;
    f.depth_unit_m = calibration_.depth_unit_m;
    f.depth = KinectRawDisparityToDepth(latest_depth_, calibration_.depth_unit_m);
    cv::cvtColor(latest_video_, f.color, cv::COLOR_RGB2BGR);
    return f;
  }

 private:
  static void DepthCallback(freenect_device* dev, void* data, uint32_t) {
    auto* self = static_cast<FreenectSource*>(freenect_get_user(dev));
    std::memcpy(self->latest_depth_.data, data, self->latest_depth_.total() * self->latest_depth_.elemSize());
    self->depth_us_ = NowUs();
    self->have_depth_ = true;
  }
  static void VideoCallback(freenect_device* dev, void* data, uint32_t) {
    auto* self = static_cast<FreenectSource*>(freenect_get_user(dev));
    std::memcpy(self->latest_video_.data, data, self->latest_video_.total() * self->latest_video_.elemSize());
    self->video_us_ = NowUs();
    self->have_video_ = true;
  }

  void Close() {
    if (dev_ != nullptr) {
      freenect_stop_depth(dev_);
      freenect_stop_video(dev_);
      freenect_close_device(dev_);
      dev_ = nullptr;
    }
    if (ctx_ != nullptr) {
      freenect_shutdown(ctx_);
      ctx_ = nullptr;
    }
  }

  CameraOptions options_;
  RgbdCalibration calibration_;
  freenect_context* ctx_ = nullptr;
  freenect_device* dev_ = nullptr;
  cv::Mat depth_buffer_, video_buffer_;   // libfreenect writes into these
  cv::Mat latest_depth_, latest_video_;   // copies made in the callbacks
  int64_t depth_us_ = 0, video_us_ = 0;
  bool have_depth_ = false, have_video_ = false;
  bool ended_ = false;
  int frames_ = 0;
};

}  // namespace

#endif  // RGBDHAND_HAVE_FREENECT

bool CameraSupportAvailable(CameraKind kind) {
  switch (kind) {
    case CameraKind::kKinect1:
#if RGBDHAND_HAVE_FREENECT
      return true;
#else
      return false;
#endif
    case CameraKind::kOpenNI2: return internal::OpenNI2Available();
  }
  return false;
}

std::unique_ptr<FrameSource> OpenCameraSource(const CameraOptions& options) {
  if (!(options.timeout_s > 0)) throw InvalidArgument("OpenCameraSource: timeout_s must be > 0");
  if (options.kind == CameraKind::kOpenNI2) return internal::OpenOpenNI2Source(options);
#if RGBDHAND_HAVE_FREENECT
  return std::make_unique<FreenectSource>(options);
#else
  throw IoError("Kinect v1: this build has no libfreenect support; install libfreenect-dev and rebuild");
#endif
}

}  // namespace rgbdhand
