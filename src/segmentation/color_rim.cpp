// The silhouette's rim decided by colour where the depth was lost (ColorRimParams).

#include <algorithm>
#include <cstdint>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "rgbdhand/error.h"
#include "seg_internal.h"

namespace rgbdhand::internal {
namespace {

// What each pixel of the working window is to the rule.
enum : uint8_t { kNone = 0, kHand = 1, kBackground = 2, kCandidate = 3 };

// Bilinear BGR at (u, v) of an 8-bit colour image; false outside it.
bool SampleBilinear(const cv::Mat& color, double u, double v, cv::Vec3f& out) {
  if (!(u >= 0 && v >= 0 && u <= color.cols - 1 && v <= color.rows - 1)) return false;
  const int x0 = std::min(int(u), color.cols - 2), y0 = std::min(int(v), color.rows - 2);  // 2 x 2 at least
  const int x1 = x0 + 1, y1 = y0 + 1;
  const float fx = float(u - x0), fy = float(v - y0);
  const cv::Vec3b* r0 = color.ptr<cv::Vec3b>(y0);
  const cv::Vec3b* r1 = color.ptr<cv::Vec3b>(y1);
  for (int ch = 0; ch < 3; ++ch) {
    const float top = r0[x0][ch] + fx * (r0[x1][ch] - r0[x0][ch]);
    const float bottom = r1[x0][ch] + fx * (r1[x1][ch] - r1[x0][ch]);
    out[ch] = top + fy * (bottom - top);
  }
  return true;
}

}  // namespace

void ColorRim(cv::Mat& silhouette, cv::Rect bbox, const cv::Mat& kept, cv::Rect kept_roi, const cv::Mat& depth,
              double depth_unit_m, const RgbdCalibration& calibration, const cv::Mat& color, const RimWrist& wrist,
              const ColorRimParams& params) {
  RequireType(silhouette, CV_8UC1, "ColorRim", "silhouette");
  RequireType(kept, CV_8UC1, "ColorRim", "kept");
  RequireType(depth, CV_16UC1, "ColorRim", "depth");
  RequireType(color, CV_8UC3, "ColorRim", "color");
  if (silhouette.size() != bbox.size() || kept.size() != kept_roi.size())
    throw InvalidArgument("ColorRim: silhouette must be bbox's size and kept kept_roi's");
  ThrowIfInvalid(params.Validate(), "ColorRim");
  if (color.size() != calibration.color.size())
    throw InvalidArgument("ColorRim: color is " + SizeString(color.size()) + " but the calibration's colour camera is " +
                          SizeString(calibration.color.size()));
  const cv::Rect full(0, 0, depth.cols, depth.rows);
  if ((bbox & full) != bbox) throw InvalidArgument("ColorRim: bbox lies outside the depth image");
  if (!(depth_unit_m > 0) || silhouette.empty() || color.rows < 2 || color.cols < 2) return;
  // Colour coarser than the depth places the outline no better than the rim rule does.
  if (calibration.color.fx < params.min_color_px_per_depth_px * calibration.depth.fx) return;

  const int w = params.window_px;
  const cv::Rect g = cv::Rect(bbox.x - w - 1, bbox.y - w - 1, bbox.width + 2 * w + 2, bbox.height + 2 * w + 2) & full;
  const int rows = g.height, cols = g.width;
  cv::Mat s(rows, cols, CV_8UC1, cv::Scalar(0)), k(rows, cols, CV_8UC1, cv::Scalar(0));
  silhouette.copyTo(s(bbox - g.tl()));
  const cv::Rect kr = kept_roi & g;
  if (!kr.empty()) kept(kr - kept_roi.tl()).copyTo(k(kr - g.tl()));
  const cv::Mat d = depth(g);

  // The hand's kept readings, and their local mean depth (9x9, from summed-area tables): the depth a
  // lost rim pixel of the hand would have, where its ray is looked up in the colour camera.
  const int stride = cols + 1;
  std::vector<int32_t> sum_z(static_cast<size_t>((rows + 1) * stride), 0), sum_n(sum_z.size(), 0);
  for (int r = 0; r < rows; ++r) {
    const uint8_t* sr = s.ptr<uint8_t>(r);
    const uint8_t* kept_row = k.ptr<uint8_t>(r);
    const uint16_t* dr = d.ptr<uint16_t>(r);
    int32_t row_z = 0, row_n = 0;
    const size_t above = static_cast<size_t>(r * stride), here = above + static_cast<size_t>(stride);
    for (int x = 0; x < cols; ++x) {
      if (sr[x] && kept_row[x] && dr[x]) {
        row_z += dr[x];
        ++row_n;
      }
      sum_z[here + x + 1] = sum_z[above + x + 1] + row_z;
      sum_n[here + x + 1] = sum_n[above + x + 1] + row_n;
    }
  }
  const int32_t n = sum_n.back();
  if (n == 0) return;
  const float mean_z = float(double(sum_z.back()) / n);
  // Mean kept reading in the 9x9 window around (x, y), or the hand's mean where there is none.
  const auto local_z = [&](int x, int y) {
    const int x0 = std::max(0, x - 4), x1 = std::min(cols, x + 5), y0 = std::max(0, y - 4), y1 = std::min(rows, y + 5);
    const auto box = [&](const std::vector<int32_t>& t) {
      return t[static_cast<size_t>(y1 * stride + x1)] - t[static_cast<size_t>(y0 * stride + x1)] -
             t[static_cast<size_t>(y1 * stride + x0)] + t[static_cast<size_t>(y0 * stride + x0)];
    };
    const int32_t count = box(sum_n);
    return count > 0 ? float(box(sum_z)) / float(count) : mean_z;
  };
  cv::Mat near;
  cv::dilate(s, near, cv::Mat(3, 3, CV_8UC1, cv::Scalar(1)), {-1, -1}, 1, cv::BORDER_CONSTANT, cv::Scalar(0));

  // Classes.
  const cv::Rect in_g = bbox - g.tl();
  cv::Mat cls(rows, cols, CV_8UC1, cv::Scalar(kNone));
  for (int r = 0; r < rows; ++r) {
    const uint8_t* sr = s.ptr<uint8_t>(r);
    const uint8_t* kept_row = k.ptr<uint8_t>(r);
    const uint8_t* nr = near.ptr<uint8_t>(r);
    const uint16_t* dr = d.ptr<uint16_t>(r);
    uint8_t* out = cls.ptr<uint8_t>(r);
    const bool row_in_box = r >= in_g.y && r < in_g.y + in_g.height;
    for (int x = 0; x < cols; ++x) {
      const bool reading = kept_row[x] && dr[x];
      if (sr[x] && reading) {
        out[x] = kHand;
      } else if (!nr[x]) {
        out[x] = reading ? kNone : kBackground;
      } else if (row_in_box && x >= in_g.x && x < in_g.x + in_g.width && !reading) {
        const cv::Point2d p(x + g.x - wrist.point.x, r + g.y - wrist.point.y);
        if (!wrist.found || p.dot(wrist.dir) >= params.wrist_guard_px) out[x] = kCandidate;
      }
    }
  }

  // Colours, for the candidates and the samples within reach of one: the pixel's ray, at its own
  // reading for the hand's pixels and at the hand's local depth for the others, in the colour camera
  // (P' = R P + T = z R (x', y', 1) + T, the ray's direction R (x', y', 1) made per row and column).
  cv::Mat needed;
  cv::dilate(cls == kCandidate, needed, cv::Mat(2 * w + 1, 2 * w + 1, CV_8UC1, cv::Scalar(1)));
  const CameraIntrinsics& kd = calibration.depth;
  const CameraIntrinsics& kc = calibration.color;
  const cv::Matx33d& R = calibration.depth_to_color.rotation;
  const cv::Vec3d& T = calibration.depth_to_color.translation_m;
  const cv::Vec3d rx(R(0, 0), R(1, 0), R(2, 0)), ry(R(0, 1), R(1, 1), R(2, 1)), rz(R(0, 2), R(1, 2), R(2, 2));
  std::vector<double> xs(static_cast<size_t>(cols));
  for (int x = 0; x < cols; ++x) xs[static_cast<size_t>(x)] = (x + g.x - kd.cx) / kd.fx;
  cv::Mat col(rows, cols, CV_32FC3, cv::Scalar::all(0));
  for (int r = 0; r < rows; ++r) {
    const uint8_t* need = needed.ptr<uint8_t>(r);
    const uint16_t* dr = d.ptr<uint16_t>(r);
    uint8_t* type = cls.ptr<uint8_t>(r);
    cv::Vec3f* cc = col.ptr<cv::Vec3f>(r);
    const cv::Vec3d row_ray = ((r + g.y - kd.cy) / kd.fy) * ry + rz;
    for (int x = 0; x < cols; ++x) {
      if (type[x] == kNone) continue;
      if (!need[x]) {
        type[x] = kNone;
        continue;
      }
      const double units = type[x] == kHand ? double(dr[x]) : double(local_z(x, r));
      const cv::Vec3d p = (units * depth_unit_m) * (xs[static_cast<size_t>(x)] * rx + row_ray) + T;
      const double inv = 1.0 / p[2];
      if (!(p[2] > 0) || !SampleBilinear(color, kc.fx * p[0] * inv + kc.cx, kc.fy * p[1] * inv + kc.cy, cc[x]))
        type[x] = kNone;
    }
  }

  // Each candidate goes to the side whose nearest colour within the window is nearer by the margin
  // (a colour mixed half and half, as a coarse colour pixel across the outline gives, decides nothing).
  // The side the candidate is on is searched first: a colour of it within the margin leaves it there.
  const float margin = float(params.min_margin), relative = float(params.min_relative_margin);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (int r = in_g.y; r < in_g.y + in_g.height; ++r) {
    const uint8_t* t = cls.ptr<uint8_t>(r);
    const float* cc = col.ptr<float>(r);
    uint8_t* o = silhouette.ptr<uint8_t>(r - in_g.y) - in_g.x;
    const int r0 = std::max(0, r - w), r1 = std::min(rows - 1, r + w);
    for (int x = in_g.x; x < in_g.x + in_g.width; ++x) {
      if (t[x] != kCandidate) continue;
      const float c0 = cc[3 * x], c1 = cc[3 * x + 1], c2 = cc[3 * x + 2];
      const int x0 = std::max(0, x - w), x1 = std::min(cols - 1, x + w);
      // Squared distance to the nearest colour of `type` in the window (stopping below `enough`).
      const auto nearest = [&](uint8_t type, float enough) {
        float best = kInf;
        for (int rr = r0; rr <= r1 && best >= enough; ++rr) {
          const uint8_t* tq = cls.ptr<uint8_t>(rr);
          const float* cq = col.ptr<float>(rr);
          for (int xx = x0; xx <= x1; ++xx) {
            if (tq[xx] != type) continue;
            const float e0 = c0 - cq[3 * xx], e1 = c1 - cq[3 * xx + 1], e2 = c2 - cq[3 * xx + 2];
            best = std::min(best, e0 * e0 + e1 * e1 + e2 * e2);
          }
        }
        return best;
      };
      const bool in = o[x] != 0;
      const float own = nearest(in ? kHand : kBackground, margin * margin);
      if (own < margin * margin || own == kInf) continue;  // the other side cannot be nearer by the margin
      // The other side wins when it is nearer by max(margin, relative (own + other)); below this it
      // does whatever the exact distance, so the search may stop there.
      const float so = std::sqrt(own);
      const float wins = std::min(so - margin, (1 - relative) * so / (1 + relative));
      const float other = nearest(in ? kBackground : kHand, wins > 0 ? 0.999f * wins * wins : 0.f);
      if (other == kInf) continue;
      const float sh = std::sqrt(in ? own : other), sb = std::sqrt(in ? other : own);
      const float need = std::max(margin, relative * (sh + sb));
      if (sh + need < sb) o[x] = 255;
      else if (sb + need < sh) o[x] = 0;
    }
  }
}

}  // namespace rgbdhand::internal
