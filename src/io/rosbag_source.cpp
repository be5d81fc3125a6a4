// OpenBagSource(): the FrameSource face of the ROS bag reader in rosbag_impl.cpp (which has to be
// compiled as C++17; see there).

#include <utility>

#include <opencv2/imgproc.hpp>

#include "io/rosbag_impl.h"
#include "rgbdhand/error.h"
#include "rgbdhand/frame_source.h"
#include "rgbdhand/image_io.h"

namespace rgbdhand {

namespace internal {

cv::Mat DecodeCompressedBgr(const uint8_t* data, size_t size, const std::string& where) {
  cv::Mat image = DecodeImage({data, size}, where);
  if (image.depth() == CV_16U) image.convertTo(image, CV_8U, 1.0 / 256);  // as cv::IMREAD_COLOR does
  if (image.depth() != CV_8U) throw IoError(where + ": a compressed colour image must be 8 or 16 bits per channel");
  cv::Mat bgr;
  if (image.channels() == 3) return image;
  if (image.channels() == 1) {
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
  } else {
    throw IoError(where + ": a compressed colour image with " + std::to_string(image.channels()) + " channels");
  }
  return bgr;
}

}  // namespace internal

#if RGBDHAND_HAVE_ROSBAG

namespace {

class BagFrameSource final : public FrameSource {
 public:
  explicit BagFrameSource(std::unique_ptr<internal::BagReader> reader) : reader_(std::move(reader)) {
    TakeReaderWarnings();
  }
  std::string Describe() const override { return reader_->Describe(); }
  int SizeHint() const override { return reader_->SizeHint(); }
  const RgbdCalibration& calibration() const override { return reader_->calibration(); }
  std::optional<RgbdFrame> Next() override {
    try {
      std::optional<RgbdFrame> f = reader_->Next();
      TakeReaderWarnings();
      return f;
    } catch (...) {
      TakeReaderWarnings();
      throw;
    }
  }

 private:
  void TakeReaderWarnings() {
    for (auto& w : reader_->TakeWarnings()) Warn(std::move(w));
  }
  std::unique_ptr<internal::BagReader> reader_;
};

}  // namespace

bool BagSupportAvailable() { return true; }

std::unique_ptr<FrameSource> OpenBagSource(const std::filesystem::path& path, const BagOptions& options) {
  if (options.max_drift_us < 0) throw InvalidArgument("OpenBagSource: max_drift_us must be >= 0");
  return std::make_unique<BagFrameSource>(internal::OpenBagReader(
      path, {options.depth_topic, options.color_topic, options.info_topic, options.calibration,
             options.max_drift_us}));
}

#else

bool BagSupportAvailable() { return false; }

std::unique_ptr<FrameSource> OpenBagSource(const std::filesystem::path& path, const BagOptions&) {
  throw IoError("cannot read ROS bag " + path.string() + ": " + internal::kNoBagSupport);
}

#endif

}  // namespace rgbdhand
