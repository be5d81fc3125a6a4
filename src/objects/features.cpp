// Object features (issue 9; docs/objects.md): HOG (cv::HOGDescriptor) over the thesis's cues -- the
// mask, the relative depth inside it, the surface normal's z component, optionally colour edges --
// on a square crop rotated so the region's principal axis is vertical, plus its metric size.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <sstream>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/objdetect.hpp>

#include "internal/check.h"
#include "objects_internal.h"
#include "rgbdhand/camera.h"
#include "rgbdhand/error.h"
#include "rgbdhand/objects.h"

namespace rgbdhand {
namespace {

constexpr int kMetricFeatures = 6;
constexpr int kShapeFeatures = 7;

/// One HOG descriptor per thread and window / cell / bins, built once (construction allocates
/// tables); two are kept, for the depth channels' window and the colour channel's.
cv::HOGDescriptor& Hog(int window, int cell, int bins) {
  struct Entry {
    int window = 0, cell = 0, bins = 0;
    std::optional<cv::HOGDescriptor> hog;
  };
  thread_local Entry cache[2];
  thread_local int next = 0;
  for (Entry& e : cache) {
    if (e.hog && e.window == window && e.cell == cell && e.bins == bins) return *e.hog;
  }
  Entry& e = cache[next];
  next = 1 - next;
  e.hog.emplace(cv::Size(window, window), cv::Size(2 * cell, 2 * cell), cv::Size(cell, cell), cv::Size(cell, cell),
                bins);
  e.window = window;
  e.cell = cell;
  e.bins = bins;
  return *e.hog;
}

int HogLength(int window, int cell, int bins) {
  const int blocks = window / cell - 1;
  return blocks * blocks * 4 * bins;
}

int HogLength(const ObjectFeatureParams& p) { return HogLength(p.window_px, p.cell_px, p.bins); }

int ColorWindow(const ObjectFeatureParams& p) { return p.color_window_px > 0 ? p.color_window_px : p.window_px; }

int ColorHogLength(const ObjectFeatureParams& p) {
  return p.color_channel ? (1 + int(p.color_match_channel)) * HogLength(ColorWindow(p), p.cell_px, p.bins) : 0;
}

int ChannelCount(const ObjectFeatureParams& p) {
  return int(p.mask_channel) + int(p.depth_channel) + int(p.normal_channel) + int(p.edge_channel);
}

/// Where the colour-context window lies in the depth channels' window: colour-window pixel w is at
/// c_d + (w - c_c) s there (the same centre, `context` times the side).
struct ColorWindowPlace {
  double c_d, c_c, s;
};
ColorWindowPlace PlaceColorWindow(int window_px, int color_px, double context) {
  return {0.5 * (window_px - 1), 0.5 * (color_px - 1), context * (window_px - 1) / double(color_px - 1)};
}

/// The colour-context window: the region crop `m` (bbox-local depth pixels to the depth channels'
/// `window_px` window) widened by `context` about its centre, sampled from the colour frame into a
/// `color_px` window. The window's corners are taken back to depth pixels, back-projected at the
/// region's depth `z_m` and projected into the colour camera; the affine map through three of them
/// is exact for a fronto-parallel patch and within a fraction of a pixel for a held object's depth
/// extent. The colour ROI is reduced first (area averaging) when it is finer than the window, so the
/// window does not alias. Returns false (window untouched) when the crop falls outside the colour
/// image.
bool ColorContextWindow(const ObjectContext& ctx, const cv::Mat& m, int window_px, cv::Point box_tl, double z_m,
                        double context, int color_px, cv::Mat& out, cv::Mat* bgr_out) {
  cv::Mat from_window;  // depth channels' window -> bbox-local depth pixels
  cv::invertAffineTransform(m, from_window);
  const cv::Matx23d inv(from_window);
  const auto [c_d, c_c, s] = PlaceColorWindow(window_px, color_px, context);
  const double last = color_px - 1;
  const cv::Point2d corners[4] = {{0, 0}, {last, 0}, {0, last}, {last, last}};
  cv::Point2f win_pts[3], col_pts[3];
  double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
  for (int i = 0; i < 4; ++i) {
    const cv::Point2d w = corners[i];
    const cv::Vec3d wd(c_d + (w.x - c_c) * s, c_d + (w.y - c_c) * s, 1);
    const cv::Vec2d d = inv * wd;
    const cv::Point3d q =
        Transform(ctx.color.depth_to_color, BackProject(ctx.intrinsics, d[0] + box_tl.x, d[1] + box_tl.y, z_m));
    if (!(q.z > 0)) return false;
    const cv::Point2d px = Project(ctx.color.intrinsics, q);
    if (i < 3) win_pts[i] = cv::Point2f(w), col_pts[i] = cv::Point2f(px);
    x0 = std::min(x0, px.x), y0 = std::min(y0, px.y), x1 = std::max(x1, px.x), y1 = std::max(y1, px.y);
  }
  const cv::Rect roi = cv::Rect(cv::Point(int(std::floor(x0)) - 2, int(std::floor(y0)) - 2),
                                cv::Point(int(std::ceil(x1)) + 3, int(std::ceil(y1)) + 3)) &
                       cv::Rect(0, 0, ctx.color.image.cols, ctx.color.image.rows);
  if (roi.width < 2 || roi.height < 2) return false;
  cv::Mat a = cv::getAffineTransform(win_pts, col_pts);  // window -> colour pixels
  a.at<double>(0, 2) -= roi.x;
  a.at<double>(1, 2) -= roi.y;
  thread_local cv::Mat gray, reduced, reduced_bgr;
  cv::cvtColor(ctx.color.image(roi), gray, cv::COLOR_BGR2GRAY);
  const cv::Mat* src = &gray;
  cv::Mat bgr_roi = ctx.color.image(roi);
  const double step = std::sqrt(std::abs(cv::determinant(a.colRange(0, 2))));  // colour px per window px
  if (step > 1.25) {
    const cv::Size small(std::max(2, int(std::lround(roi.width / step))), std::max(2, int(std::lround(roi.height / step))));
    cv::resize(gray, reduced, small, 0, 0, cv::INTER_AREA);
    if (bgr_out) {
      cv::resize(bgr_roi, reduced_bgr, small, 0, 0, cv::INTER_AREA);
      bgr_roi = reduced_bgr;
    }
    const double sx = double(small.width) / roi.width, sy = double(small.height) / roi.height;
    a.row(0) *= sx;
    a.row(1) *= sy;
    // Pixel centres: x_small = (x + 0.5) sx - 0.5.
    a.at<double>(0, 2) += 0.5 * sx - 0.5;
    a.at<double>(1, 2) += 0.5 * sy - 0.5;
    src = &reduced;
  }
  cv::warpAffine(*src, out, a, cv::Size(color_px, color_px), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_REPLICATE);
  if (bgr_out)
    cv::warpAffine(bgr_roi, *bgr_out, a, cv::Size(color_px, color_px), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                   cv::BORDER_REPLICATE);
  return true;
}

/// The colour-match channel (ObjectFeatureParams::color_match_channel): `bgr`, the colour-context
/// window, as the likeness of each pixel to the object's own colour, and kColorMatchValues values.
/// `mask` is the region's mask in the same window. The object's colour is the per-channel median
/// under the mask eroded by a pixel (registration slack). Likeness: the synthetic and real shading
/// of a surface scales its colour, so chromaticity (B, G over B + G + R + 30, damped for dark pixels)
/// carries the most weight and log brightness a little: exp(-d_chroma^2 / (2 0.04^2) - d_log^2 /
/// (2 0.5^2)), 0..255. The values: the object-coloured weight outside the mask (dilated by a
/// pixel) in the window's right half (away from the hand once the crop is mirrored) and in its left
/// half, each over the number of mask pixels the object's colour was taken from.
constexpr int kColorMatchValues = 2;
void ColorMatch(const cv::Mat& bgr, const cv::Mat& mask, cv::Mat& out, float values[kColorMatchValues]) {
  values[0] = values[1] = 0;
  out.create(bgr.size(), CV_8UC1);  // every pixel is written below (or zeroed when there is no sample)
  thread_local cv::Mat inner, outer;
  cv::erode(mask, inner, cv::Mat());
  // A region too thin to erode gives its colour from the mask itself (not by assigning the
  // thread_local, which would then alias the caller's mask on the next call).
  const cv::Mat& sample = cv::countNonZero(inner) < 4 ? mask : inner;
  int hist[3][256] = {};
  int n = 0;
  for (int r = 0; r < bgr.rows; ++r) {
    const cv::Vec3b* c = bgr.ptr<cv::Vec3b>(r);
    const uint8_t* m = sample.ptr<uint8_t>(r);
    for (int x = 0; x < bgr.cols; ++x) {
      if (!m[x]) continue;
      ++n;
      for (int ch = 0; ch < 3; ++ch) ++hist[ch][c[x][ch]];
    }
  }
  if (n == 0) {
    out.setTo(0);
    return;
  }
  double ref[3];
  for (int ch = 0; ch < 3; ++ch) {
    int acc = 0, v = 0;
    while (v < 255 && (acc += hist[ch][v]) * 2 < n) ++v;
    ref[ch] = v;
  }
  constexpr double kDamp = 30;  // dark pixels' chromaticity is noise
  const double ref_sum = ref[0] + ref[1] + ref[2] + kDamp;
  const double ref_b = ref[0] / ref_sum, ref_g = ref[1] / ref_sum, ref_log = std::log(ref_sum);
  constexpr double kChroma = 1.0 / (2 * 0.04 * 0.04), kLog = 1.0 / (2 * 0.5 * 0.5);
  cv::dilate(mask, outer, cv::Mat());
  double right = 0, left = 0;
  const int half = bgr.cols / 2;
  for (int r = 0; r < bgr.rows; ++r) {
    const cv::Vec3b* c = bgr.ptr<cv::Vec3b>(r);
    const uint8_t* m = outer.ptr<uint8_t>(r);
    uint8_t* o = out.ptr<uint8_t>(r);
    for (int x = 0; x < bgr.cols; ++x) {
      const double sum = double(c[x][0]) + c[x][1] + c[x][2] + kDamp;
      const double db = c[x][0] / sum - ref_b, dg = c[x][1] / sum - ref_g, dl = std::log(sum) - ref_log;
      const double like = std::exp(-(db * db + dg * dg) * kChroma - dl * dl * kLog);
      o[x] = cv::saturate_cast<uint8_t>(255 * like);
      if (!m[x]) (x >= half ? right : left) += like;
    }
  }
  values[0] = static_cast<float>(right / n);
  values[1] = static_cast<float>(left / n);
}

/// Silhouette and surface shape (kShapeFeatures values): solidity, the holes' share of the outline
/// (a mug's handle ring), the deepest concavity over the hull's size, the RMS distance of the visible
/// points from their plane (metres) and over the region's size, and the quadratic bulge of the
/// surface along its two in-plane axes (metres at the region's half extents; a cylinder's curved
/// side, a bowl, a flat book or box face).
void ShapeFeatures(const cv::Mat& mask, const cv::Mat& z, cv::Point offset, const CameraIntrinsics& k,
                   std::vector<float>& out) {
  thread_local std::vector<std::vector<cv::Point>> contours;
  thread_local std::vector<cv::Vec4i> hierarchy;
  contours.clear();
  hierarchy.clear();
  cv::findContours(mask, contours, hierarchy, cv::RETR_CCOMP, cv::CHAIN_APPROX_NONE);
  int outer = -1;
  double outer_area = 0;
  for (int i = 0; i < static_cast<int>(contours.size()); ++i) {
    if (hierarchy[static_cast<size_t>(i)][3] >= 0) continue;
    const double a = cv::contourArea(contours[static_cast<size_t>(i)]);
    if (outer < 0 || a > outer_area) outer = i, outer_area = a;
  }
  double solidity = 1, holes = 0, defect = 0;
  if (outer >= 0 && contours[static_cast<size_t>(outer)].size() >= 3) {
    const std::vector<cv::Point>& c = contours[static_cast<size_t>(outer)];
    std::vector<int> hull;
    cv::convexHull(c, hull, false, false);
    std::vector<cv::Point> hull_pts;
    for (int i : hull) hull_pts.push_back(c[static_cast<size_t>(i)]);
    const double hull_area = cv::contourArea(hull_pts);
    const double area = cv::countNonZero(mask);
    if (hull_area > 0) solidity = std::min(1.0, area / (hull_area + 0.5 * cv::arcLength(hull_pts, true) + 1));
    for (int ch = hierarchy[static_cast<size_t>(outer)][2]; ch >= 0; ch = hierarchy[static_cast<size_t>(ch)][0])
      holes += cv::contourArea(contours[static_cast<size_t>(ch)]);
    holes /= std::max(outer_area, 1.0);
    if (hull.size() >= 3) {
      std::vector<cv::Vec4i> defects;
      try {
        cv::convexityDefects(c, hull, defects);
      } catch (const cv::Exception&) {
        defects.clear();  // self-intersecting outline: no concavity measure
      }
      for (const cv::Vec4i& d : defects) defect = std::max(defect, d[3] / 256.0);
      defect /= std::sqrt(std::max(hull_area, 1.0));
    }
  }
  // The visible points in metres (back-projected once), their plane (PCA) and a quadratic in the
  // plane's frame.
  thread_local std::vector<cv::Vec3d> points;
  points.clear();
  cv::Matx33d cov = cv::Matx33d::zeros();
  cv::Vec3d mean(0, 0, 0);
  for (int r = 0; r < z.rows; ++r) {
    const float* zr = z.ptr<float>(r);
    for (int c = 0; c < z.cols; ++c) {
      if (!(zr[c] > 0)) continue;
      const cv::Vec3d q(BackProject(k, c + offset.x, r + offset.y, zr[c]));
      points.push_back(q);
      mean += q;
      cov += q * q.t();
    }
  }
  const int n = static_cast<int>(points.size());
  double rms = 0, rms_rel = 0, bulge_u = 0, bulge_v = 0;
  if (n >= 12) {
    mean *= 1.0 / n;
    cov = cov * (1.0 / n) - mean * mean.t();
    cv::Matx31d evals;
    cv::Matx33d evecs;
    cv::eigen(cov, evals, evecs);  // descending: rows 0, 1 span the plane, row 2 is its normal
    rms = std::sqrt(std::max(evals(2), 0.0));
    rms_rel = rms / std::max(std::sqrt(std::max(evals(0), 0.0)), 1e-6);
    const cv::Vec3d e0(evecs(0, 0), evecs(0, 1), evecs(0, 2)), e1(evecs(1, 0), evecs(1, 1), evecs(1, 2));
    cv::Vec3d e2(evecs(2, 0), evecs(2, 1), evecs(2, 2));
    if (e2[2] > 0) e2 = -e2;  // towards the camera
    // Least squares h = a u^2 + b v^2 + c uv + d u + e v + f over the points (normal equations,
    // upper triangle accumulated, then mirrored).
    cv::Matx<double, 6, 6> A = cv::Matx<double, 6, 6>::zeros();
    cv::Matx<double, 6, 1> bvec = cv::Matx<double, 6, 1>::zeros();
    double umax = 0, vmax = 0;
    for (const cv::Vec3d& point : points) {
      const cv::Vec3d q = point - mean;
      const double u = q.dot(e0), v = q.dot(e1), h = q.dot(e2);
      umax = std::max(umax, std::abs(u));
      vmax = std::max(vmax, std::abs(v));
      const double f[6] = {u * u, v * v, u * v, u, v, 1};
      for (int i = 0; i < 6; ++i) {
        bvec(i) += f[i] * h;
        for (int j = i; j < 6; ++j) A(i, j) += f[i] * f[j];
      }
    }
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < i; ++j) A(i, j) = A(j, i);
    cv::Matx<double, 6, 1> x;
    if (cv::solve(A, bvec, x, cv::DECOMP_SVD)) {
      bulge_u = x(0) * umax * umax;
      bulge_v = x(1) * vmax * vmax;
    }
  }
  for (double v : {solidity, holes, defect, rms, rms_rel, bulge_u, bulge_v})
    out.push_back(static_cast<float>(std::isfinite(v) ? v : 0));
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
  if (ChannelCount(*this) == 0 && !color_channel && !metric && !shape)
    e.push_back("at least one channel or metric must be on");
  if (!(min_elongation >= 1) || !std::isfinite(min_elongation)) fail("min_elongation must be >= 1", min_elongation);
  if (!(depth_range_m > 0) || !std::isfinite(depth_range_m)) fail("depth_range_m must be > 0", depth_range_m);
  if (!(color_context >= 1 && color_context <= 3)) fail("color_context must be in [1, 3]", color_context);
  if (color_match_channel && !color_channel) e.push_back("color_match_channel needs color_channel (its window)");
  if (color_window_px != 0 && !(color_window_px >= 16 && color_window_px <= 256 && cell_px >= 2 &&
                                color_window_px % cell_px == 0))
    fail("color_window_px must be 0 (the window) or a multiple of cell_px in [16, 256]", color_window_px);
  return e;
}

int ObjectFeatureParams::ScalarCount() const {
  return (metric ? kMetricFeatures : 0) + (shape ? kShapeFeatures : 0) +
         (color_channel && color_match_channel ? kColorMatchValues : 0);
}

int ObjectFeatureParams::Length() const {
  if (!Validate().empty()) return 0;
  return ChannelCount(*this) * HogLength(*this) + ColorHogLength(*this) + ScalarCount();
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
  if (p.mirror && std::isfinite(object.hand_px.x) && std::isfinite(object.hand_px.y)) {
    // The hand on the left: mirror the crop when the palm centre maps to its right half.
    const double hx = object.hand_px.x - box.x, hy = object.hand_px.y - box.y;
    const double wx = M.at<double>(0, 0) * hx + M.at<double>(0, 1) * hy + M.at<double>(0, 2);
    if (wx > 0.5 * (p.window_px - 1)) {
      for (int j = 0; j < 3; ++j) M.at<double>(0, j) = -M.at<double>(0, j);
      M.at<double>(0, 2) += p.window_px - 1;
    }
  }
  const cv::Size win(p.window_px, p.window_px);

  std::vector<float> out;
  out.reserve(static_cast<size_t>(p.Length()));
  cv::HOGDescriptor& hog = Hog(p.window_px, p.cell_px, p.bins);
  thread_local std::vector<float> desc;
  thread_local cv::Mat warped;
  for (const cv::Mat* ch : {&mask_ch, &depth_ch, &normal_ch, &edge_ch}) {
    if (ch->empty()) continue;
    cv::warpAffine(*ch, warped, M, win, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0));
    hog.compute(warped, desc);
    out.insert(out.end(), desc.begin(), desc.end());
  }
  float match_values[kColorMatchValues] = {0, 0};
  if (p.color_channel) {
    const int cw = ColorWindow(p);  // may be finer than the depth channels' (color_window_px)
    thread_local cv::Mat bgr, color_mask, match;
    if (!ctx.color.image.empty() && ColorContextWindow(ctx, M, p.window_px, box.tl(), zm, p.color_context, cw,
                                                       warped, p.color_match_channel ? &bgr : nullptr)) {
      cv::HOGDescriptor& color_hog = Hog(cw, p.cell_px, p.bins);
      color_hog.compute(warped, desc);
      out.insert(out.end(), desc.begin(), desc.end());
      if (p.color_match_channel) {
        // The region's mask in the colour window (the inverse of PlaceColorWindow after M).
        const auto [c_d, c_c, s] = PlaceColorWindow(p.window_px, cw, p.color_context);
        cv::Mat to_color = M / s;
        to_color.at<double>(0, 2) += c_c - c_d / s;
        to_color.at<double>(1, 2) += c_c - c_d / s;
        cv::warpAffine(mask, color_mask, to_color, cv::Size(cw, cw), cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
        ColorMatch(bgr, color_mask, match, match_values);
        color_hog.compute(match, desc);
        out.insert(out.end(), desc.begin(), desc.end());
      }
    } else {
      out.insert(out.end(), static_cast<size_t>(ColorHogLength(p)), 0.f);  // no colour: blank channels
    }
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
  if (p.shape) ShapeFeatures(mask, z, box.tl(), k, out);
  if (p.color_channel && p.color_match_channel) out.insert(out.end(), match_values, match_values + kColorMatchValues);
  return out;
}

}  // namespace rgbdhand
