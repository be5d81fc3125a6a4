#include "rgbdhand/hand.h"

namespace rgbdhand {

cv::Mat PaintHandLabels(const std::vector<HandObservation>& hands, cv::Size size) {
  cv::Mat labels(size, CV_8UC1, cv::Scalar(0));
  const cv::Rect frame(0, 0, size.width, size.height);
  for (const HandObservation& h : hands) {
    if (h.mask.empty() || h.id <= 0 || h.id > 255) continue;
    const cv::Rect r = h.bbox_px & frame;
    if (r.empty()) continue;
    const cv::Mat src = h.mask(cv::Rect(r.x - h.bbox_px.x, r.y - h.bbox_px.y, r.width, r.height));
    labels(r).setTo(cv::Scalar(h.id), src);
  }
  return labels;
}

}  // namespace rgbdhand
