// FrameSource basics and the recording-folder source. The bag and camera sources live in
// rosbag_source.cpp, freenect_source.cpp and openni2_source.cpp.

#include "rgbdhand/frame_source.h"

#include <utility>

#include "rgbdhand/error.h"

namespace rgbdhand {

RgbdFrame FrameSource::Read(int index) const {
  throw IoError(Describe() + ": no random access (Read(" + std::to_string(index) +
                ")); use Next()");
}

std::vector<std::string> FrameSource::TakeWarnings() { return std::exchange(warnings_, {}); }

namespace {

class RecordingSource final : public FrameSource {
 public:
  explicit RecordingSource(RecordingReader reader) : reader_(std::move(reader)) {}

  std::string Describe() const override {
    const RecordingInfo& info = reader_.info();
    return ToString(info.layout) + " recording " + info.path.string() + " (" +
           std::to_string(reader_.size()) + " frames" + (info.has_color ? "" : ", depth only") + ")";
  }
  int SizeHint() const override { return reader_.size(); }
  const RgbdCalibration& calibration() const override { return reader_.info().calibration; }
  bool random_access() const override { return true; }
  RgbdFrame Read(int index) const override { return reader_.Read(index); }

  std::optional<RgbdFrame> Next() override {
    if (next_ >= reader_.size()) return std::nullopt;
    RgbdFrame frame = reader_.Read(next_);
    ++next_;
    return frame;
  }

 private:
  RecordingReader reader_;
  int next_ = 0;
};

}  // namespace

std::unique_ptr<FrameSource> OpenRecordingSource(const std::filesystem::path& path,
                                                 const RecordingOptions& options) {
  return std::make_unique<RecordingSource>(RecordingReader::Open(path, options));
}

}  // namespace rgbdhand
