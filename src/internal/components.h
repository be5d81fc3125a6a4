#pragma once

// Statistics of connected components from the label image of cv::connectedComponents.
// cv::connectedComponentsWithStats gives the same numbers (the same labels; centroids as integer
// sums divided by the area), but its statistics visitor runs per pixel and sums in double: on a
// 512x424 frame it took 1.6 ms against 0.3 ms for the labelling alone, on a 90x90 hand mask 33
// against 18 us. This one pass over the labels costs about a third of the labelling.

#include <algorithm>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace rgbdhand::internal {

struct ComponentStats {
  int64_t area = 0;
  int x0 = INT32_MAX, y0 = INT32_MAX, x1 = -1, y1 = -1;  ///< Bounding box, inclusive corners.
  int64_t sum_x = 0, sum_y = 0;                          ///< Centroid = sum / area.
  cv::Rect Box() const { return area ? cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1) : cv::Rect(); }
  cv::Point2d Centroid() const {
    return {static_cast<double>(sum_x) / static_cast<double>(area), static_cast<double>(sum_y) / static_cast<double>(area)};
  }
};

/// Statistics of labels 0..n-1 of `labels` (CV_32S); label 0 (background) is left empty.
inline std::vector<ComponentStats> StatsOfLabels(const cv::Mat& labels, int n) {
  std::vector<ComponentStats> stats(static_cast<size_t>(std::max(n, 2)));
  for (int r = 0; r < labels.rows; ++r) {
    const int* l = labels.ptr<int>(r);
    for (int c = 0; c < labels.cols; ++c) {
      // Runs of background are common (grown parts, the area around a hand): eight labels per test.
      if ((c & 7) == 0 && c + 8 <= labels.cols) {
        int any = 0;
        for (int i = 0; i < 8; ++i) any |= l[c + i];
        if (any == 0) {
          c += 7;
          continue;
        }
      }
      const int k = l[c];
      if (k == 0) continue;
      ComponentStats& q = stats[static_cast<size_t>(k)];
      ++q.area;
      q.x0 = std::min(q.x0, c);
      q.x1 = std::max(q.x1, c);
      q.y0 = std::min(q.y0, r);
      q.y1 = r;
      q.sum_x += c;
      q.sum_y += r;
    }
  }
  return stats;
}

}  // namespace rgbdhand::internal
