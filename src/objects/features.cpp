// Object features (issue 9; docs/objects.md): HOG (cv::HOGDescriptor) over the thesis's cues -- the
// mask, the relative depth inside it, the surface normal's z component, optionally colour edges --
// on a square crop rotated so the region's principal axis is vertical, plus its metric size.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <sstream>

#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include "internal/check.h"
#include "objects_internal.h"
#include "rgbdhand/error.h"
#include "rgbdhand/objects.h"

namespace rgbdhand {
namespace {

constexpr int kMetricFeatures = 6;

/// One HOG descriptor per thread and parameter set, built once (construction allocates tables).
cv::HOGDescriptor& Hog(const ObjectFeatureParams& p) {
  struct Cache {
    int window = 0, cell = 0, bins = 0;
    std::optional<cv::HOGDescriptor> hog;
  };
  thread_local Cache cache;
  if (!cache.hog || cache.window != p.window_px || cache.cell != p.cell_px || cache.bins != p.bins) {
    cache.hog.emplace(cv::Size(p.window_px, p.window_px), cv::Size(2 * p.cell_px, 2 * p.cell_px),
                      cv::Size(p.cell_px, p.cell_px), cv::Size(p.cell_px, p.cell_px), p.bins);
    cache.window = p.window_px;
    cache.cell = p.cell_px;
    cache.bins = p.bins;
  }
  return *cache.hog;
}

int HogLength(const ObjectFeatureParams& p) {
  const int blocks = p.window_px / p.cell_px - 1;
  return blocks * blocks * 4 * p.bins;
}

int ChannelCount(const ObjectFeatureParams& p) {
  return int(p.mask_channel) + int(p.depth_channel) + int(p.normal_channel) + int(p.edge_channel);
}

}  // namespace

std::vector<std::string> ObjectFeatureParams::Validate() const {
  std::vector<std::string> e;
  auto fail = [&](const std::string& what, double got) {
    std::ostringstream s;
    s << what << " (got " << got << ")";
    e.push_back(s.str());
  };
  if (!(cell_px >= 2 && cell_px <= 64)) fail("cell_px must be in [2, 64]", cell_px);
  if (!(window_px >= 16 && window_px <= 256)) fail("window_px must be in [16, 256]", window_px);
  else if (cell_px >= 2 && (window_px % cell_px != 0 || window_px / cell_px < 2))
    fail("window_px must be a multiple of cell_px of at least 2 cells", window_px);
  if (!(bins >= 2 && bins <= 36)) fail("bins must be in [2, 36]", bins);
  if (ChannelCount(*this) == 0 && !metric) e.push_back("at least one channel or metric must be on");
  if (!(min_elongation >= 1) || !std::isfinite(min_elongation)) fail("min_elongation must be >= 1", min_elongation);
  if (!(depth_range_m > 0) || !std::isfinite(depth_range_m)) fail("depth_range_m must be > 0", depth_range_m);
  return e;
}

int ObjectFeatureParams::Length() const {
  if (!Validate().empty()) return 0;
  return ChannelCount(*this) * HogLength(*this) + (metric ? kMetricFeatures : 0);
}

std::vector<float> ObjectFeatures(const ObjectContext& ctx, const DetectedObject& object,
                                  const ObjectFeatureParams& p) {
  constexpr const char* kFn = "ObjectFeatures";
  internal::CheckObjectContext(ctx, kFn);
  ThrowIfInvalid(p.Validate(), std::string(kFn) + ": params");
  if (object.mask.empty() || object.area_px <= 0)
    throw InvalidArgument(std::string(kFn) + ": object must have a mask");
  internal::RequireType(object.mask, CV_8UC1, kFn, "object.mask");
  const cv::Rect box = object.bbox_px;
  if (object.mask.size() != box.size() || (box & cv::Rect(0, 0, ctx.depth.cols, ctx.depth.rows)) != box)
    throw InvalidArgument(std::string(kFn) + ": object.mask must have object.bbox_px's size inside the depth image");
  if (p.edge_channel && ctx.color_at_depth.empty())
    throw InvalidArgument(std::string(kFn) + ": the edge channel needs ctx.color_at_depth");

  const CameraIntrinsics& k = ctx.intrinsics;
  const cv::Mat depth = ctx.depth(box);
  const cv::Mat& mask = object.mask;
  const int rows = box.height, cols = box.width;

  // Depth in metres inside the mask (0 elsewhere), smoothed over the mask for the normals.
  cv::Mat z(rows, cols, CV_32F), w(rows, cols, CV_32F);
  std::vector<float> zs;
  zs.reserve(static_cast<size_t>(object.area_px));
  for (int r = 0; r < rows; ++r) {
    const uint8_t* m = mask.ptr<uint8_t>(r);
    const uint16_t* d = depth.ptr<uint16_t>(r);
    float* zr = z.ptr<float>(r);
    float* wr = w.ptr<float>(r);
    for (int c = 0; c < cols; ++c) {
      const bool ok = m[c] && d[c];
      zr[c] = ok ? static_cast<float>(d[c] * ctx.depth_unit_m) : 0.f;
      wr[c] = ok ? 1.f : 0.f;
      if (ok) zs.push_back(zr[c]);
    }
  }
  if (zs.empty()) throw InvalidArgument(std::string(kFn) + ": object has no valid depth");
  double zm = object.surface_center_m.z;
  if (!(std::isfinite(zm) && zm > 0)) {
    std::nth_element(zs.begin(), zs.begin() + static_cast<std::ptrdiff_t>(zs.size() / 2), zs.end());
    zm = zs[zs.size() / 2];
  }

  cv::Mat mask_ch, depth_ch, normal_ch, edge_ch;
  if (p.mask_channel) mask_ch = mask != 0;
  if (p.depth_channel) {
    depth_ch = cv::Mat::zeros(rows, cols, CV_8UC1);
    const double g = 127.0 / p.depth_range_m;
    for (int r = 0; r < rows; ++r) {
      const float* zr = z.ptr<float>(r);
      uint8_t* o = depth_ch.ptr<uint8_t>(r);
      for (int c = 0; c < cols; ++c)
        if (zr[c] > 0) o[c] = cv::saturate_cast<uint8_t>(std::clamp(128.0 + (zm - zr[c]) * g, 1.0, 255.0));
    }
  }
  if (p.normal_channel) {
    cv::Mat zb, wb;
    cv::blur(z, zb, cv::Size(3, 3), cv::Point(-1, -1), cv::BORDER_CONSTANT);
    cv::blur(w, wb, cv::Size(3, 3), cv::Point(-1, -1), cv::BORDER_CONSTANT);
    normal_ch = cv::Mat::zeros(rows, cols, CV_8UC1);
    auto at = [&](int r, int c) -> float {
      if (r < 0 || r >= rows || c < 0 || c >= cols) return 0.f;
      const float ww = wb.at<float>(r, c);
      return ww > 0.2f ? zb.at<float>(r, c) / ww : 0.f;
    };
    for (int r = 0; r < rows; ++r) {
      const float* zr = z.ptr<float>(r);
      uint8_t* o = normal_ch.ptr<uint8_t>(r);
      for (int c = 0; c < cols; ++c) {
        if (zr[c] <= 0) continue;
        const float z0 = at(r, c);
        const float zl = at(r, c - 1), zrt = at(r, c + 1), zu = at(r - 1, c), zd = at(r + 1, c);
        const double step = z0 / std::sqrt(k.fx * k.fy);  // metres per pixel
        double gx = 0, gy = 0;
        if (zl > 0 && zrt > 0) gx = (zrt - zl) / (2 * step);
        else if (zrt > 0) gx = (zrt - z0) / step;
        else if (zl > 0) gx = (z0 - zl) / step;
        if (zu > 0 && zd > 0) gy = (zd - zu) / (2 * step);
        else if (zd > 0) gy = (zd - z0) / step;
        else if (zu > 0) gy = (z0 - zu) / step;
        const double nz = 1.0 / std::sqrt(1 + gx * gx + gy * gy);
        o[c] = cv::saturate_cast<uint8_t>(std::max(1.0, 255.0 * nz));
      }
    }
  }
  if (p.edge_channel) {
    cv::Mat gray;
    cv::cvtColor(ctx.color_at_depth(box), gray, cv::COLOR_BGR2GRAY);
    cv::Canny(gray, edge_ch, 50, 150);
    cv::Mat near;
    cv::dilate(mask, near, cv::Mat());
    edge_ch.setTo(0, near == 0);
  }

  // Principal axis and the crop: centroid to the window centre, major axis vertical.
  const cv::Moments mo = cv::moments(mask, true);
  const double mc = mo.m10 / std::max(mo.m00, 1.0), mr = mo.m01 / std::max(mo.m00, 1.0);
  const double mu20 = mo.mu20 / std::max(mo.m00, 1.0), mu02 = mo.mu02 / std::max(mo.m00, 1.0),
               mu11 = mo.mu11 / std::max(mo.m00, 1.0);
  const double theta = 0.5 * std::atan2(2 * mu11, mu20 - mu02) * 180.0 / CV_PI;  // (-90, 90]
  const double common = std::sqrt(4 * mu11 * mu11 + (mu20 - mu02) * (mu20 - mu02));
  const double l1 = 0.5 * (mu20 + mu02 + common), l2 = 0.5 * (mu20 + mu02 - common);
  const double elongation = l2 > 1e-9 ? std::sqrt(l1 / l2) : 1e9;
  double angle = 0;
  if (p.rotate && elongation >= p.min_elongation) {
    // The smallest rotation that puts the major axis on the vertical or the horizontal: a roll of
    // the hand is undone, but a wide object (a bowl) stays wide and a tall one (a bottle) tall.
    angle = theta > 0 ? theta - 90 : theta + 90;  // major axis vertical, (-90, 90]
    if (angle > 45) angle -= 90;
    else if (angle < -45) angle += 90;
  }
  // Extent of the rotated region.
  const double ca = std::cos(angle * CV_PI / 180), sa = std::sin(angle * CV_PI / 180);
  double ext = 1;
  for (int r = 0; r < rows; ++r) {
    const uint8_t* m = mask.ptr<uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      if (!m[c]) continue;
      const double x = c - mc, y = r - mr;
      ext = std::max({ext, std::abs(ca * x + sa * y), std::abs(-sa * x + ca * y)});
    }
  }
  const double side = 2 * ext + 2;
  const double scale = 0.92 * p.window_px / side;
  cv::Mat M = cv::getRotationMatrix2D(cv::Point2f(static_cast<float>(mc), static_cast<float>(mr)), angle, scale);
  M.at<double>(0, 2) += 0.5 * (p.window_px - 1) - mc;
  M.at<double>(1, 2) += 0.5 * (p.window_px - 1) - mr;
  const cv::Size win(p.window_px, p.window_px);

  std::vector<float> out;
  out.reserve(static_cast<size_t>(p.Length()));
  cv::HOGDescriptor& hog = Hog(p);
  thread_local std::vector<float> desc;
  thread_local cv::Mat warped;
  for (const cv::Mat* ch : {&mask_ch, &depth_ch, &normal_ch, &edge_ch}) {
    if (ch->empty()) continue;
    cv::warpAffine(*ch, warped, M, win, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
    hog.compute(warped, desc);
    out.insert(out.end(), desc.begin(), desc.end());
  }
  if (p.metric) {
    const double wm = std::isfinite(object.extent_m[0]) ? object.extent_m[0] : 0;
    const double hm = std::isfinite(object.extent_m[1]) ? object.extent_m[1] : 0;
    const double dm = std::isfinite(object.extent_m[2]) ? object.extent_m[2] : 0;
    const double am = std::isfinite(object.area_m2) ? object.area_m2 : 0;
    out.push_back(static_cast<float>(wm));
    out.push_back(static_cast<float>(hm));
    out.push_back(static_cast<float>(dm));
    out.push_back(static_cast<float>(std::sqrt(am)));
    out.push_back(static_cast<float>(hm > 0 ? wm / hm : 0));
    out.push_back(static_cast<float>(wm * hm > 0 ? am / (wm * hm) : 0));
  }
  return out;
}

}  // namespace rgbdhand
