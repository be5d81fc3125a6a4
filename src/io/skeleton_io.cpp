// The Haar upper-body cascade behind SkeletonEstimator (issue 11; docs/skeleton.md).

#include "rgbdhand/skeleton_io.h"

#include <fstream>

#include <opencv2/objdetect.hpp>

#include "rgbdhand/error.h"

namespace rgbdhand {
namespace {

class HaarUpperBodyDetector : public UpperBodyDetector {
 public:
  explicit HaarUpperBodyDetector(cv::CascadeClassifier cascade) : cascade_(std::move(cascade)) {}
  std::vector<cv::Rect> Detect(const cv::Mat& grey, cv::Size min_size, cv::Size max_size) override {
    std::vector<cv::Rect> found;
    if (grey.empty() || grey.cols < min_size.width || grey.rows < min_size.height) return found;
    cascade_.detectMultiScale(grey, found, 1.1, 3, 0, min_size, max_size);
    return found;
  }

 private:
  cv::CascadeClassifier cascade_;
};

}  // namespace

std::shared_ptr<UpperBodyDetector> LoadHaarUpperBodyDetector(const std::string& cascade_path) {
  const std::string hint = " (Debian's opencv-data package installs it: apt-get install opencv-data)";
  if (!std::ifstream(cascade_path).good()) {
    throw IoError("LoadHaarUpperBodyDetector: cannot open cascade file '" + cascade_path + "'" + hint);
  }
  cv::CascadeClassifier cascade;
  bool ok = false;
  try {
    ok = cascade.load(cascade_path);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok || cascade.empty()) {
    throw IoError("LoadHaarUpperBodyDetector: '" + cascade_path + "' is not a Haar cascade" + hint);
  }
  return std::make_shared<HaarUpperBodyDetector>(std::move(cascade));
}

}  // namespace rgbdhand
