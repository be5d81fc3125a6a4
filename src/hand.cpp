#include "rgbdhand/hand.h"

namespace rgbdhand {

namespace {

cv::Mat Paint(const std::vector<HandObservation>& hands, cv::Size size, bool silhouettes) {
  cv::Mat labels(size, CV_8UC1, cv::Scalar(0));
  const cv::Rect frame(0, 0, size.width, size.height);
  for (const HandObservation& h : hands) {
    const cv::Mat& pixels = silhouettes ? h.Silhouette() : h.mask;
    if (pixels.empty() || h.id <= 0 || h.id > 255) continue;
    const cv::Rect r = h.bbox_px & frame;
    if (r.empty()) continue;
    const cv::Mat src = pixels(cv::Rect(r.x - h.bbox_px.x, r.y - h.bbox_px.y, r.width, r.height));
    labels(r).setTo(cv::Scalar(h.id), src);
  }
  return labels;
}

}  // namespace

cv::Mat PaintHandLabels(const std::vector<HandObservation>& hands, cv::Size size) { return Paint(hands, size, false); }

cv::Mat PaintHandSilhouettes(const std::vector<HandObservation>& hands, cv::Size size) {
  return Paint(hands, size, true);
}

}  // namespace rgbdhand
