// The object held next to a hand (issue 9; docs/objects.md): a region grown from the hand's border
// through depth continuity inside a region of interest around the palm, minus the hand (and skin),
// the forearm corridor, the body and supporting planes; then its centre, size and distance.

#include <algorithm>
#include <limits>
#include <cmath>
#include <cstdint>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "objects_internal.h"
#include "rgbdhand/error.h"
#include "rgbdhand/objects.h"

namespace rgbdhand {
namespace {

void Range(std::vector<std::string>& e, const char* name, double v, double lo, double hi,
           bool lo_open = false) {
  const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
  if (!ok) {
    std::ostringstream s;
    s << name << " must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "] (got " << v << ")";
    e.push_back(s.str());
  }
}

// Region labels inside the ROI.
enum : uint8_t { kOut = 0, kCandidate = 1, kHand = 2, kGrown = 3, kAttached = 4 };

double Percentile(std::vector<double>& v, double q) {
  if (v.empty()) return kNaN;
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
  return v[i];
}

// Removes from `region` (CV_8UC1 255, ROI of the depth) the pixels of a near-horizontal plane when
// its inliers cover at least plane_min_area_m2. Deterministic (fixed RNG seed).
void RemoveSupportingPlane(cv::Mat& region, const cv::Mat& depth_roi, cv::Point offset,
                           const ObjectContext& ctx, const ObjectSegmentParams& p) {
  const CameraIntrinsics& k = ctx.intrinsics;
  constexpr int kMaxSamples = 400;
  int count = 0;
  for (int r = 0; r < region.rows; ++r) count += cv::countNonZero(region.row(r));
  if (count < 3) return;
  const int stride = std::max(1, count / kMaxSamples);
  std::vector<cv::Vec3d> pts;
  std::vector<double> foot;  // m^2 per sample (pixel footprint x stride)
  pts.reserve(static_cast<size_t>(count / stride + 1));
  int n = 0;
  for (int r = 0; r < region.rows; ++r) {
    const uint8_t* m = region.ptr<uint8_t>(r);
    const uint16_t* d = depth_roi.ptr<uint16_t>(r);
    for (int c = 0; c < region.cols; ++c) {
      if (!m[c] || (n++ % stride) != 0) continue;
      const double z = d[c] * ctx.depth_unit_m;
      pts.emplace_back((c + offset.x - k.cx) * z / k.fx, (r + offset.y - k.cy) * z / k.fy, z);
      foot.push_back(z * z / (k.fx * k.fy) * stride);
    }
  }
  if (pts.size() < 3) return;
  const double cos_tilt = std::cos(p.plane_max_tilt_deg * CV_PI / 180.0);
  cv::RNG rng(0x5eed0b1);
  double best_area = 0;
  cv::Vec3d best_n;
  double best_d = 0;
  const int np = static_cast<int>(pts.size());
  for (int it = 0; it < p.plane_iterations; ++it) {
    const cv::Vec3d& a = pts[static_cast<size_t>(rng.uniform(0, np))];
    const cv::Vec3d& b = pts[static_cast<size_t>(rng.uniform(0, np))];
    const cv::Vec3d& c = pts[static_cast<size_t>(rng.uniform(0, np))];
    cv::Vec3d nrm = (b - a).cross(c - a);
    const double len = cv::norm(nrm);
    if (len < 1e-9) continue;
    nrm /= len;
    if (std::abs(nrm[1]) < cos_tilt) continue;
    const double dd = nrm.dot(a);
    double area = 0;
    for (size_t i = 0; i < pts.size(); ++i)
      if (std::abs(nrm.dot(pts[i]) - dd) < p.plane_inlier_m) area += foot[i];
    if (area > best_area) {
      best_area = area;
      best_n = nrm;
      best_d = dd;
    }
  }
  if (best_area < p.plane_min_area_m2) return;
  for (int r = 0; r < region.rows; ++r) {
    uint8_t* m = region.ptr<uint8_t>(r);
    const uint16_t* d = depth_roi.ptr<uint16_t>(r);
    for (int c = 0; c < region.cols; ++c) {
      if (!m[c]) continue;
      const double z = d[c] * ctx.depth_unit_m;
      const cv::Vec3d q((c + offset.x - k.cx) * z / k.fx, (r + offset.y - k.cy) * z / k.fy, z);
      if (std::abs(best_n.dot(q) - best_d) < p.plane_inlier_m) m[c] = 0;
    }
  }
}

/// Joins the parts depth continuity could not reach (ObjectSegmentParams::attach_gap_px): each
/// 8-connected component of candidates near the grown region, small next to it, whose mean depth
/// lies between the region's nearest pixel and attach_behind_m behind its deepest. The work is done
/// in a window around the region (its box grown by a margin); a component that reaches the window's
/// edge inside the ROI is larger than it looks there (the body, an arm) and never joins.
bool AttachPartsOnce(cv::Mat& label, const cv::Mat& depth_roi, int grown_area, const ObjectSegmentParams& p,
                     double unit) {
  if (grown_area <= 0) return false;
  uint16_t zmin = std::numeric_limits<uint16_t>::max(), zmax = 0;
  int r0 = label.rows, r1 = -1, c0 = label.cols, c1 = -1;
  for (int r = 0; r < label.rows; ++r) {
    const uint8_t* l = label.ptr<uint8_t>(r);
    const uint16_t* d = depth_roi.ptr<uint16_t>(r);
    for (int c = 0; c < label.cols; ++c) {
      if (l[c] != kGrown && l[c] != kAttached) continue;
      zmin = std::min(zmin, d[c]);
      zmax = std::max(zmax, d[c]);
      r0 = std::min(r0, r), r1 = std::max(r1, r), c0 = std::min(c0, c), c1 = std::max(c1, c);
    }
  }
  if (r1 < 0) return false;
  const int margin = 4 * p.attach_gap_px;
  const cv::Rect win = cv::Rect(c0 - margin, r0 - margin, c1 - c0 + 1 + 2 * margin, r1 - r0 + 1 + 2 * margin) &
                       cv::Rect(0, 0, label.cols, label.rows);
  cv::Mat lw = label(win);
  const cv::Mat dw = depth_roi(win);
  cv::Mat comp, stats, centroids;
  const int n = cv::connectedComponentsWithStats(lw == kCandidate, comp, stats, centroids, 8, CV_32S);
  if (n <= 1) return false;
  cv::Mat near;
  const int s = 2 * p.attach_gap_px + 1;
  cv::dilate((lw == kGrown) | (lw == kAttached), near, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(s, s)));
  std::vector<uint8_t> touches(static_cast<size_t>(n), 0), join(static_cast<size_t>(n), 0);
  std::vector<double> depth_sum(static_cast<size_t>(n), 0);
  for (int r = 0; r < win.height; ++r) {
    const int* id = comp.ptr<int>(r);
    const uint8_t* nr = near.ptr<uint8_t>(r);
    const uint16_t* d = dw.ptr<uint16_t>(r);
    for (int c = 0; c < win.width; ++c) {
      if (id[c] <= 0) continue;
      depth_sum[static_cast<size_t>(id[c])] += d[c];
      if (nr[c]) touches[static_cast<size_t>(id[c])] = 1;
    }
  }
  const double hi = zmax + p.attach_behind_m / unit, max_area = p.attach_max_fraction * grown_area;
  bool any = false;
  for (int i = 1; i < n; ++i) {
    const int area = stats.at<int>(i, cv::CC_STAT_AREA);
    const int x = stats.at<int>(i, cv::CC_STAT_LEFT), y = stats.at<int>(i, cv::CC_STAT_TOP);
    const int w = stats.at<int>(i, cv::CC_STAT_WIDTH), h = stats.at<int>(i, cv::CC_STAT_HEIGHT);
    const bool cut = (x == 0 && win.x > 0) || (y == 0 && win.y > 0) ||
                     (x + w == win.width && win.br().x < label.cols) || (y + h == win.height && win.br().y < label.rows);
    const double mean = depth_sum[static_cast<size_t>(i)] / std::max(area, 1);
    join[static_cast<size_t>(i)] =
        touches[static_cast<size_t>(i)] && !cut && area <= max_area && mean >= zmin && mean <= hi;
    any |= join[static_cast<size_t>(i)] != 0;
  }
  if (!any) return false;
  for (int r = 0; r < win.height; ++r) {
    const int* id = comp.ptr<int>(r);
    uint8_t* l = lw.ptr<uint8_t>(r);
    for (int c = 0; c < win.width; ++c)
      if (id[c] > 0 && join[static_cast<size_t>(id[c])]) l[c] = kAttached;
  }
  return true;
}

/// AttachPartsOnce in rounds: a part joined in one round brings the next within reach (the sensor's
/// edge holes cut a thin handle into pieces).
void AttachParts(cv::Mat& label, const cv::Mat& depth_roi, int grown_area, const ObjectSegmentParams& p,
                 double unit) {
  constexpr int kRounds = 3;
  for (int round = 0; round < kRounds; ++round)
    if (!AttachPartsOnce(label, depth_roi, grown_area, p, unit)) break;
}

}  // namespace

namespace internal {

void CheckObjectContext(const ObjectContext& ctx, const char* function) {
  RequireType(ctx.depth, CV_16UC1, function, "ctx.depth");
  RequireSize(ctx.depth, ctx.intrinsics.size(), function, "ctx.depth", "ctx.intrinsics");
  if (!(ctx.depth_unit_m > 0) || !std::isfinite(ctx.depth_unit_m)) {
    std::ostringstream s;
    s << function << ": ctx.depth_unit_m must be > 0 (objects need metric depth; got "
      << ctx.depth_unit_m << ")";
    throw InvalidArgument(s.str());
  }
  if (!ctx.skin_at_depth.empty()) {
    RequireType(ctx.skin_at_depth, CV_8UC1, function, "ctx.skin_at_depth");
    RequireSize(ctx.skin_at_depth, ctx.depth.size(), function, "ctx.skin_at_depth", "ctx.depth");
  }
  if (!ctx.color_at_depth.empty()) {
    RequireType(ctx.color_at_depth, CV_8UC3, function, "ctx.color_at_depth");
    RequireSize(ctx.color_at_depth, ctx.depth.size(), function, "ctx.color_at_depth", "ctx.depth");
  }
  if (!ctx.color.image.empty()) {
    RequireType(ctx.color.image, CV_8UC3, function, "ctx.color.image");
    RequireSize(ctx.color.image, ctx.color.intrinsics.size(), function, "ctx.color.image", "ctx.color.intrinsics");
    ThrowIfInvalid(ctx.color.intrinsics.Validate("ctx.color.intrinsics"), function);
  }
}

bool MeasureObject(const ObjectContext& ctx, const cv::Mat& mask_roi, cv::Point offset,
                   const ObjectSegmentParams& p, DetectedObject& obj) {
  const CameraIntrinsics& k = ctx.intrinsics;
  const cv::Mat depth_roi = ctx.depth(cv::Rect(offset, mask_roi.size()));
  std::vector<double> xs, ys, zs;
  const size_t reserve = static_cast<size_t>(mask_roi.rows) * static_cast<size_t>(mask_roi.cols) / 2;
  xs.reserve(reserve);
  ys.reserve(reserve);
  zs.reserve(reserve);
  double area_m2 = 0;
  int min_c = mask_roi.cols, max_c = -1, min_r = mask_roi.rows, max_r = -1;
  double sc = 0, sr = 0, scc = 0, srr = 0, scr = 0;
  int n_all = 0;
  for (int r = 0; r < mask_roi.rows; ++r) {
    const uint8_t* m = mask_roi.ptr<uint8_t>(r);
    const uint16_t* d = depth_roi.ptr<uint16_t>(r);
    for (int c = 0; c < mask_roi.cols; ++c) {
      if (!m[c]) continue;
      ++n_all;
      min_c = std::min(min_c, c);
      max_c = std::max(max_c, c);
      min_r = std::min(min_r, r);
      max_r = std::max(max_r, r);
      sc += c;
      sr += r;
      scc += double(c) * c;
      srr += double(r) * r;
      scr += double(c) * r;
      if (!d[c]) continue;
      const double z = d[c] * ctx.depth_unit_m;
      xs.push_back((c + offset.x - k.cx) * z / k.fx);
      ys.push_back((r + offset.y - k.cy) * z / k.fy);
      zs.push_back(z);
      area_m2 += z * z / (k.fx * k.fy);
    }
  }
  if (zs.size() < 3) return false;
  obj.area_px = n_all;
  obj.area_m2 = area_m2;
  obj.bbox_px = cv::Rect(offset.x + min_c, offset.y + min_r, max_c - min_c + 1, max_r - min_r + 1);
  obj.mask = mask_roi(cv::Rect(min_c, min_r, max_c - min_c + 1, max_r - min_r + 1)).clone();
  const double z5 = Percentile(zs, 0.05), z95 = Percentile(zs, 0.95);
  const double zm = Percentile(zs, 0.5);
  obj.surface_center_m = {Percentile(xs, 0.5), Percentile(ys, 0.5), zm};
  // Principal axes of the pixel set; width = extent along the axis nearer the image's horizontal.
  const double nn = n_all;
  const double mc = sc / nn, mr = sr / nn;
  const double cxx = scc / nn - mc * mc, cyy = srr / nn - mr * mr, cxy = scr / nn - mc * mr;
  const double theta = 0.5 * std::atan2(2 * cxy, cxx - cyy);  // major axis angle from +x
  double ux = std::cos(theta), uy = std::sin(theta);            // major axis
  if (std::abs(uy) > std::abs(ux)) {                            // major is the more vertical one
    const double t = ux;
    ux = -uy;
    uy = t;
  }
  // (ux, uy) is now the more horizontal axis; (-uy, ux) the more vertical one.
  std::vector<double> a, b;
  a.reserve(static_cast<size_t>(n_all));
  b.reserve(static_cast<size_t>(n_all));
  for (int r = 0; r < mask_roi.rows; ++r) {
    const uint8_t* m = mask_roi.ptr<uint8_t>(r);
    for (int c = 0; c < mask_roi.cols; ++c) {
      if (!m[c]) continue;
      a.push_back((c - mc) * ux + (r - mr) * uy);
      b.push_back(-(c - mc) * uy + (r - mr) * ux);
    }
  }
  const double m_per_px = zm / std::sqrt(k.fx * k.fy);
  const double width_px = Percentile(a, 0.98) - Percentile(a, 0.02) + 1;
  const double height_px = Percentile(b, 0.98) - Percentile(b, 0.02) + 1;
  obj.extent_m = {width_px * m_per_px, height_px * m_per_px, z95 - z5};
  SetObjectCenter(ctx, ObjectCenterPushM("", obj.extent_m[0], p.center_push_fraction), obj);
  return true;
}

void SetObjectCenter(const ObjectContext& ctx, double push_m, DetectedObject& obj) {
  const cv::Point3d s = obj.surface_center_m;
  const double len = std::sqrt(s.dot(s));
  if (!(len > 0)) return;
  obj.center_m = s + s * (push_m / len);
  obj.distance_m = len + push_m;
  obj.center_px = Project(ctx.intrinsics, obj.center_m);
}

}  // namespace internal

std::vector<std::string> ObjectSegmentParams::Validate() const {
  std::vector<std::string> e;
  Range(e, "search_radius_m", search_radius_m, 0.05, 2, true);
  Range(e, "grow_step_m", grow_step_m, 0, 0.2, true);
  if (strict_grow_step_m != 0 && !(strict_grow_step_m > 0 && strict_grow_step_m < grow_step_m)) {
    std::ostringstream m;
    m << "strict_grow_step_m must be 0 (off) or in (0, grow_step_m = " << grow_step_m << ") (got "
      << strict_grow_step_m << ")";
    e.push_back(m.str());
  }
  Range(e, "touch_step_m", touch_step_m, 0, 0.5, true);
  Range(e, "max_behind_palm_m", max_behind_palm_m, 0, 10, true);
  Range(e, "max_before_palm_m", max_before_palm_m, 0, 10, true);
  Range(e, "touch_gap_px", touch_gap_px, 1, 10);
  Range(e, "forearm_half_width_m", forearm_half_width_m, 0, 0.5);
  Range(e, "arm_inner_m", arm_inner_m, 0, search_radius_m, true);
  Range(e, "arm_exit_fraction", arm_exit_fraction, 0, 1, true);
  Range(e, "arm_exit_behind_m", arm_exit_behind_m, 0, 10, true);
  Range(e, "arm_min_px", arm_min_px, 1, 1e9);
  Range(e, "skin_dilate_px", skin_dilate_px, 0, 15);
  Range(e, "open_px", open_px, 0, 5);
  Range(e, "attach_gap_px", attach_gap_px, 0, 10);
  Range(e, "attach_behind_m", attach_behind_m, 0, 0.5, true);
  Range(e, "attach_max_fraction", attach_max_fraction, 0, 1, true);
  Range(e, "min_area_m2", min_area_m2, 0, 10, true);
  if (!(max_area_m2 > min_area_m2) || !std::isfinite(max_area_m2)) {
    std::ostringstream s;
    s << "max_area_m2 must be > min_area_m2 (got " << max_area_m2 << " <= " << min_area_m2 << ")";
    e.push_back(s.str());
  }
  Range(e, "min_area_px", min_area_px, 1, 1e9);
  Range(e, "plane_inlier_m", plane_inlier_m, 0, 1, true);
  Range(e, "plane_max_tilt_deg", plane_max_tilt_deg, 0, 90);
  Range(e, "plane_min_area_m2", plane_min_area_m2, 0, 100, true);
  Range(e, "plane_iterations", plane_iterations, 1, 1000);
  Range(e, "center_push_fraction", center_push_fraction, 0, 2);
  return e;
}

double ObjectCenterPushM(const std::string& category, double visible_width_m, double fallback_fraction) {
  const double half = std::isfinite(visible_width_m) ? 0.5 * visible_width_m : 0.0;
  if (category == "cup" || category == "mug" || category == "bottle" || category == "bowl")
    return 0.87 * half;
  if (category == "box") return half;
  if (category == "book") return 0.015;
  return fallback_fraction * half;
}

std::optional<DetectedObject> SegmentHeldObject(const ObjectContext& ctx, const HandObservation& hand,
                                                const ObjectSegmentParams& p) {
  constexpr const char* kFn = "SegmentHeldObject";
  internal::CheckObjectContext(ctx, kFn);
  ThrowIfInvalid(p.Validate(), std::string(kFn) + ": params");
  if (hand.mask.empty() || hand.bbox_px.empty()) return std::nullopt;
  internal::RequireType(hand.mask, CV_8UC1, kFn, "hand.mask");
  if (hand.mask.size() != hand.bbox_px.size())
    throw InvalidArgument(std::string(kFn) + ": hand.mask must have hand.bbox_px's size (got " +
                          internal::SizeString(hand.mask.size()) + " for a box of " +
                          internal::SizeString(hand.bbox_px.size()) + ")");
  const CameraIntrinsics& k = ctx.intrinsics;
  const cv::Rect frame(0, 0, ctx.depth.cols, ctx.depth.rows);
  const cv::Rect hand_box = hand.bbox_px & frame;
  if (hand_box.empty()) return std::nullopt;
  const double unit = ctx.depth_unit_m;

  // The palm's depth and 3D centre.
  double zp = hand.palm_center_m.z;
  if (!(std::isfinite(zp) && zp > 0)) zp = hand.mean_depth_m;
  if (!(std::isfinite(zp) && zp > 0)) {
    double sum = 0;
    int n = 0;
    for (int r = hand_box.y; r < hand_box.br().y; ++r) {
      const uint8_t* m = hand.mask.ptr<uint8_t>(r - hand.bbox_px.y);
      const uint16_t* d = ctx.depth.ptr<uint16_t>(r);
      for (int c = hand_box.x; c < hand_box.br().x; ++c)
        if (m[c - hand.bbox_px.x] && d[c]) sum += d[c], ++n;
    }
    if (n == 0) return std::nullopt;
    zp = sum / n * unit;
  }
  cv::Point3d palm = hand.palm_center_m;
  if (!(std::isfinite(palm.x) && std::isfinite(palm.y) && std::isfinite(palm.z)))
    palm = BackProject(k, hand.palm_center_px.x, hand.palm_center_px.y, zp);

  // Region of interest: the sphere's projection (at its nearest depth) around the palm, plus the hand.
  const double R = p.search_radius_m;
  const int half =
      static_cast<int>(std::ceil(R * std::max(k.fx, k.fy) / std::max(zp, 0.1)));
  const cv::Point pc(static_cast<int>(std::lround(hand.palm_center_px.x)),
                     static_cast<int>(std::lround(hand.palm_center_px.y)));
  const cv::Rect roi = (cv::Rect(pc.x - half, pc.y - half, 2 * half + 1, 2 * half + 1) | hand_box) & frame;
  if (roi.empty()) return std::nullopt;
  const cv::Mat depth_roi = ctx.depth(roi);

  cv::Mat skin_roi;
  const bool use_skin = !ctx.skin_at_depth.empty();
  if (use_skin) {
    if (p.skin_dilate_px > 0) {
      const int s = 2 * p.skin_dilate_px + 1;
      cv::dilate(ctx.skin_at_depth(roi), skin_roi,
                 cv::getStructuringElement(cv::MORPH_RECT, cv::Size(s, s)));
    } else {
      skin_roi = ctx.skin_at_depth(roi);
    }
  }

  const double z_lo = (zp - p.max_before_palm_m) / unit, z_hi = (zp + p.max_behind_palm_m) / unit;
  const double R2 = R * R;
  cv::Mat label(roi.size(), CV_8UC1);
  cv::Mat dist2(roi.size(), CV_32F);  // squared 3D distance from the palm of candidates, m^2
  for (int r = 0; r < roi.height; ++r) {
    const int row = r + roi.y;
    const uint16_t* d = depth_roi.ptr<uint16_t>(r);
    uint8_t* l = label.ptr<uint8_t>(r);
    float* d2 = dist2.ptr<float>(r);
    const uint8_t* sk = use_skin ? skin_roi.ptr<uint8_t>(r) : nullptr;
    const bool hand_row = row >= hand.bbox_px.y && row < hand.bbox_px.br().y;
    const uint8_t* hm = hand_row ? hand.mask.ptr<uint8_t>(row - hand.bbox_px.y) : nullptr;
    const double yn = (row - k.cy) / k.fy;
    for (int c = 0; c < roi.width; ++c) {
      const int col = c + roi.x;
      l[c] = kOut;
      if (!d[c]) continue;
      const bool in_hand = hm && col >= hand.bbox_px.x && col < hand.bbox_px.br().x &&
                           hm[col - hand.bbox_px.x];
      const bool skin = sk && sk[c];
      if (in_hand && (!use_skin || skin)) {
        l[c] = kHand;
        continue;
      }
      if (skin) continue;  // skin is never the object
      if (d[c] < z_lo || d[c] > z_hi) continue;
      const double z = d[c] * unit;
      const double dx = (col - k.cx) / k.fx * z - palm.x, dy = yn * z - palm.y, dz = z - palm.z;
      const double q = dx * dx + dy * dy + dz * dz;
      if (q > R2) continue;
      d2[c] = static_cast<float>(q);
      l[c] = kCandidate;
    }
  }

  // Seeds: candidates within touch_gap_px of a hand pixel of similar depth; then 4-connected growing.
  const double touch_units = p.touch_step_m / unit;
  std::vector<int> seeds, queue;
  queue.reserve(static_cast<size_t>(roi.area() / 4));
  const int gap = p.touch_gap_px;
  for (int r = 0; r < roi.height; ++r) {
    const uint8_t* l = label.ptr<uint8_t>(r);
    const uint16_t* d = depth_roi.ptr<uint16_t>(r);
    for (int c = 0; c < roi.width; ++c) {
      if (l[c] != kHand) continue;
      for (int rr = std::max(0, r - gap); rr <= std::min(roi.height - 1, r + gap); ++rr) {
        uint8_t* ln = label.ptr<uint8_t>(rr);
        const uint16_t* dn = depth_roi.ptr<uint16_t>(rr);
        for (int cc = std::max(0, c - gap); cc <= std::min(roi.width - 1, c + gap); ++cc) {
          if (ln[cc] != kCandidate) continue;
          if (std::abs(double(dn[cc]) - double(d[c])) > touch_units) continue;
          ln[cc] = kGrown;
          seeds.push_back(rr * roi.width + cc);
        }
      }
    }
  }
  if (seeds.empty()) return std::nullopt;
  const auto grow = [&](double step_units) {
    queue.clear();
    for (const int s : seeds) {
      uint8_t& l = label.at<uint8_t>(s / roi.width, s % roi.width);
      if (l == kCandidate || l == kGrown) l = kGrown, queue.push_back(s);
    }
    for (size_t qi = 0; qi < queue.size(); ++qi) {
      const int r = queue[qi] / roi.width, c = queue[qi] % roi.width;
      const double d0 = depth_roi.at<uint16_t>(r, c);
      constexpr int kDr[4] = {-1, 1, 0, 0}, kDc[4] = {0, 0, -1, 1};
      for (int i = 0; i < 4; ++i) {
        const int rr = r + kDr[i], cc = c + kDc[i];
        if (rr < 0 || rr >= roi.height || cc < 0 || cc >= roi.width) continue;
        uint8_t& ln = label.at<uint8_t>(rr, cc);
        if (ln != kCandidate) continue;
        if (std::abs(double(depth_roi.at<uint16_t>(rr, cc)) - d0) > step_units) continue;
        ln = kGrown;
        queue.push_back(rr * roi.width + cc);
      }
    }
  };

  // The arm: components of the grown region outside an inner ball around the palm that reach far
  // from the palm (in 3D, or behind it) are arms (or the body, a table); they are taken out, with the
  // corridor inside the ball that leads to them (the forearm next to the fist), and the region is
  // grown again without them. Returns whether anything was taken out.
  const auto remove_arms = [&](double step_units) {
    bool any = false;
    if (p.forearm_half_width_m <= 0) return any;
    const float exit2 = static_cast<float>(std::pow(p.arm_exit_fraction * R, 2));
    const float inner2 = static_cast<float>(std::pow(p.arm_inner_m, 2));
    const float ring2 = static_cast<float>(std::pow(p.arm_inner_m + 0.5 * p.forearm_half_width_m * 2, 2));
    const double exit_units = (zp + p.arm_exit_behind_m) / unit;
    cv::Mat outer(roi.size(), CV_8UC1, cv::Scalar(0));
    for (const int q : queue) {
      const int r = q / roi.width, c = q % roi.width;
      if (dist2.at<float>(r, c) > inner2) outer.at<uint8_t>(r, c) = 255;
    }
    cv::Mat comp;
    const int n = cv::connectedComponents(outer, comp, 8, CV_32S);
    if (n > 1) {
      std::vector<int> exits(static_cast<size_t>(n), 0);
      for (const int q : queue) {
        const int r = q / roi.width, c = q % roi.width;
        const int id = comp.at<int>(r, c);
        if (id > 0 && (dist2.at<float>(r, c) > exit2 || depth_roi.at<uint16_t>(r, c) > exit_units))
          ++exits[static_cast<size_t>(id)];
      }
      std::vector<cv::Point2d> dirs;  // per arm: the mean direction of its pixels just outside the ball
      std::vector<double> sx(static_cast<size_t>(n), 0), sy(static_cast<size_t>(n), 0);
      for (const int q : queue) {
        const int r = q / roi.width, c = q % roi.width;
        const int id = comp.at<int>(r, c);
        if (id <= 0 || exits[static_cast<size_t>(id)] < p.arm_min_px) continue;
        any = true;
        label.at<uint8_t>(r, c) = kOut;
        if (dist2.at<float>(r, c) < ring2) {
          sx[static_cast<size_t>(id)] += c + roi.x - hand.palm_center_px.x;
          sy[static_cast<size_t>(id)] += r + roi.y - hand.palm_center_px.y;
        }
      }
      for (int id = 1; id < n; ++id) {
        const double len = std::hypot(sx[static_cast<size_t>(id)], sy[static_cast<size_t>(id)]);
        if (len > 0) dirs.emplace_back(sx[static_cast<size_t>(id)] / len, sy[static_cast<size_t>(id)] / len);
      }
      if (any) {
        const double half_px = p.forearm_half_width_m * std::sqrt(k.fx * k.fy) / zp;
        for (int r = 0; r < roi.height; ++r) {
          uint8_t* l = label.ptr<uint8_t>(r);
          const double vy = r + roi.y - hand.palm_center_px.y;
          for (int c = 0; c < roi.width; ++c) {
            if (l[c] != kGrown && l[c] != kCandidate) continue;
            l[c] = kCandidate;
            const double vx = c + roi.x - hand.palm_center_px.x;
            for (const cv::Point2d& u : dirs) {
              if (vx * u.x + vy * u.y > 0 && std::abs(vx * u.y - vy * u.x) < half_px) {
                l[c] = kOut;
                break;
              }
            }
          }
        }
        grow(step_units);
      }
    }
    return any;
  };
  // The grown region with the default step; when the arm removal took more than half of it, also
  // with the stricter step, and the larger result is kept: an object pressed against the body or
  // lying along the forearm is one component with it at the default step (a cylinder's silhouette
  // edge is its radius behind its front, within a few centimetres of the shirt behind it) and would
  // go with it. (Run after every removal, the second pass cost 0.08 ms per hand for the same
  // detections; docs/objects.md.)
  const cv::Mat seeded = p.strict_grow_step_m > 0 ? label.clone() : cv::Mat();
  // `queue` holds the pixels of the last growth, which are the region's.
  grow(p.grow_step_m / unit);
  const size_t grown_with_arms = queue.size();
  size_t grown = grown_with_arms;
  if (remove_arms(p.grow_step_m / unit)) {
    grown = queue.size();
    if (p.strict_grow_step_m > 0 && 2 * grown < grown_with_arms) {
      const cv::Mat first = label;
      label = seeded;
      grow(p.strict_grow_step_m / unit);
      remove_arms(p.strict_grow_step_m / unit);
      if (queue.size() <= grown) label = first;
      else grown = queue.size();
    }
  }

  if (p.attach_gap_px > 0) AttachParts(label, depth_roi, static_cast<int>(grown), p, unit);

  cv::Mat region = (label == kGrown);
  bool attached = false;
  if (p.attach_gap_px > 0) {
    const cv::Mat parts = (label == kAttached);
    attached = cv::countNonZero(parts) > 0;
    region |= parts;
  }
  if (p.open_px > 0) {
    const int s = 2 * p.open_px + 1;
    cv::morphologyEx(region, region, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(s, s)));
  }
  if (p.remove_planes) RemoveSupportingPlane(region, depth_roi, roi.tl(), ctx, p);

  // The largest component touching the hand (within the opening's reach). Attached parts are
  // apart from the region by up to attach_gap_px: they are linked to it by their dilation.
  cv::Mat link = region;
  if (attached) {
    cv::Mat grown_parts;
    const int s = 2 * p.attach_gap_px + 1;
    cv::dilate(region & (label == kAttached), grown_parts, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(s, s)));
    link = region | grown_parts;
  }
  cv::Mat cc_labels;
  const int ncc = cv::connectedComponents(link, cc_labels, 8, CV_32S);
  if (ncc <= 1) return std::nullopt;
  cv::Mat hand_near = (label == kHand);
  {
    const int s = 2 * (p.open_px + p.touch_gap_px) + 1;
    cv::dilate(hand_near, hand_near, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(s, s)));
  }
  // Per component: its object pixels (the links are not), whether they touch the hand, their box.
  struct Part {
    int area = 0;
    bool touches = false;
    int r0 = std::numeric_limits<int>::max(), r1 = -1, c0 = std::numeric_limits<int>::max(), c1 = -1;
  };
  std::vector<Part> parts(static_cast<size_t>(ncc));
  for (int r = 0; r < roi.height; ++r) {
    const int* cl = cc_labels.ptr<int>(r);
    const uint8_t* h = hand_near.ptr<uint8_t>(r);
    const uint8_t* g = region.ptr<uint8_t>(r);
    for (int c = 0; c < roi.width; ++c) {
      if (cl[c] <= 0 || !g[c]) continue;
      Part& q = parts[static_cast<size_t>(cl[c])];
      ++q.area;
      q.touches |= h[c] != 0;
      q.r0 = std::min(q.r0, r), q.r1 = std::max(q.r1, r), q.c0 = std::min(q.c0, c), q.c1 = std::max(q.c1, c);
    }
  }
  int best = 0;
  for (int i = 1; i < ncc; ++i) {
    const Part& q = parts[static_cast<size_t>(i)];
    if (q.touches && q.area > parts[static_cast<size_t>(best)].area) best = i;
  }
  const Part& chosen = parts[static_cast<size_t>(best)];
  if (best == 0 || chosen.area < p.min_area_px) return std::nullopt;
  const cv::Rect box(chosen.c0, chosen.r0, chosen.c1 - chosen.c0 + 1, chosen.r1 - chosen.r0 + 1);
  cv::Mat mask = (cc_labels(box) == best) & region(box);

  DetectedObject obj;
  obj.hand_id = hand.id;
  obj.hand_px = hand.palm_center_px;
  if (!internal::MeasureObject(ctx, mask, roi.tl() + box.tl(), p, obj)) return std::nullopt;
  if (obj.area_m2 < p.min_area_m2 || obj.area_m2 > p.max_area_m2) return std::nullopt;
  return obj;
}

std::optional<DetectedObject> ObjectFromMask(const ObjectContext& ctx, const cv::Mat& mask, int hand_id,
                                             const ObjectSegmentParams& p) {
  constexpr const char* kFn = "ObjectFromMask";
  internal::CheckObjectContext(ctx, kFn);
  ThrowIfInvalid(p.Validate(), std::string(kFn) + ": params");
  internal::RequireType(mask, CV_8UC1, kFn, "mask");
  internal::RequireSize(mask, ctx.depth.size(), kFn, "mask", "ctx.depth");
  const cv::Rect box = cv::boundingRect(mask);
  if (box.empty()) return std::nullopt;
  const cv::Mat m = mask(box) != 0;
  DetectedObject obj;
  obj.hand_id = hand_id;
  if (!internal::MeasureObject(ctx, m, box.tl(), p, obj)) return std::nullopt;
  return obj;
}

}  // namespace rgbdhand
