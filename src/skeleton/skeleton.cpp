// Upper-body skeletons from depth (issue 11; docs/skeleton.md): per person a cleaned mask, the head
// and neck from the silhouette's top (the narrowest row), shoulders and the rest from body
// proportions in head lengths, the torso centre from the distance transform's maximum in the trunk,
// the arms from the pixels in front of the body that reach each segmented hand (a two-segment fit
// weighted by the thesis's extended distance transform), hanging arms from the silhouette's sides.
// An optional upper-body detector confirms the person.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "rgbdhand/error.h"
#include "rgbdhand/skeleton.h"

namespace rgbdhand {
namespace {

using internal::Positive;
using internal::Range;

constexpr size_t J(BodyJoint j) { return static_cast<size_t>(j); }

// Everything about one person's region of interest.
struct PersonView {
  cv::Rect roi;       // The person's bbox in the depth image.
  cv::Mat depth;      // CV_16UC1 view of frame.depth at roi.
  cv::Mat mask;       // Cleaned person mask, roi size.
  cv::Mat body;       // Head and trunk: mask without hands, arms in front and far pixels.
  bool metric = false;
  double unit_m = 0;
  double median_units = 0;
  const CameraIntrinsics* k = nullptr;
};

// Opening, then blobs below min_blob_px dropped. Returns a new mask.
cv::Mat CleanMask(const cv::Mat& mask, const SkeletonParams& p) {
  cv::Mat out;
  if (p.open_px > 0) {
    const cv::Mat kernel =
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * p.open_px + 1, 2 * p.open_px + 1));
    cv::morphologyEx(mask, out, cv::MORPH_OPEN, kernel);
  } else {
    out = mask.clone();
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(out, labels, stats, centroids, 8, CV_32S);
  std::vector<uint8_t> keep(static_cast<size_t>(n), 0);
  for (int i = 1; i < n; ++i) keep[static_cast<size_t>(i)] = stats.at<int>(i, cv::CC_STAT_AREA) >= p.min_blob_px;
  for (int r = 0; r < out.rows; ++r) {
    uint8_t* m = out.ptr<uint8_t>(r);
    const int* l = labels.ptr<int>(r);
    for (int c = 0; c < out.cols; ++c) m[c] = keep[static_cast<size_t>(l[c])] ? 255 : 0;
  }
  return out;
}

// Median depth (units) of the valid pixels of `mask` in a (2 radius + 1)^2 window; 0 when none.
// `near_units` > 0 keeps only depths within `tol_units` of it.
double RobustDepth(const cv::Mat& depth, const cv::Mat& mask, cv::Point2d at, int radius,
                   double near_units = 0, double tol_units = 0) {
  std::array<uint16_t, 441> v{};
  radius = std::min(radius, 10);
  size_t n = 0;
  const int r0 = static_cast<int>(std::lround(at.y)), c0 = static_cast<int>(std::lround(at.x));
  for (int r = std::max(0, r0 - radius); r <= std::min(depth.rows - 1, r0 + radius); ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const uint8_t* m = mask.ptr<uint8_t>(r);
    for (int c = std::max(0, c0 - radius); c <= std::min(depth.cols - 1, c0 + radius); ++c) {
      if (!m[c] || !d[c]) continue;
      if (near_units > 0 && std::abs(d[c] - near_units) > tol_units) continue;
      v[n++] = d[c];
    }
  }
  if (n == 0) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(n / 2), v.begin() + static_cast<std::ptrdiff_t>(n));
  return v[n / 2];
}

// A joint from a surface pixel (roi coordinates) seen at `depth_units`, pushed back along the
// viewing ray by `half_depth_m`.
JointEstimate MakeJoint(const PersonView& v, cv::Point2d roi_px, double depth_units, double half_depth_m,
                        double confidence) {
  JointEstimate j;
  const cv::Point2d px(roi_px.x + v.roi.x, roi_px.y + v.roi.y);
  j.px = px;
  j.confidence = confidence;
  if (v.metric && depth_units > 0) {
    const cv::Point3d s = BackProject(*v.k, px.x, px.y, depth_units * v.unit_m);
    const double len = cv::norm(s);
    j.m = s + s * (half_depth_m / len);
    j.px = Project(*v.k, j.m);
  }
  return j;
}

// A joint from a metric centre (3D known).
JointEstimate JointFromPoint(const PersonView& v, const cv::Point3d& m, double confidence) {
  JointEstimate j;
  j.m = m;
  j.px = Project(*v.k, m);
  j.confidence = confidence;
  return j;
}

// The run of `mask` in row r that contains column c or is nearest to it (within max_gap); small
// holes (<= 2 px) inside a run are bridged. false when none.
bool RunAt(const cv::Mat& mask, int r, double c, int max_gap, int* left, int* right) {
  const uint8_t* m = mask.ptr<uint8_t>(r);
  const int ci = std::clamp(static_cast<int>(std::lround(c)), 0, mask.cols - 1);
  int seed = -1;
  for (int d = 0; d <= max_gap && seed < 0; ++d) {
    if (ci - d >= 0 && m[ci - d]) seed = ci - d;
    else if (ci + d < mask.cols && m[ci + d]) seed = ci + d;
  }
  if (seed < 0) return false;
  int l = seed, rr = seed;
  for (int gap = 0, x = seed - 1; x >= 0; --x) {
    if (m[x]) { l = x; gap = 0; } else if (++gap > 2) break;
  }
  for (int gap = 0, x = seed + 1; x < mask.cols; ++x) {
    if (m[x]) { rr = x; gap = 0; } else if (++gap > 2) break;
  }
  *left = l;
  *right = rr;
  return true;
}

// Head, neck and the head length from the top of the body mask.
struct HeadFit {
  bool ok = false;
  int top_row = 0;
  cv::Point2d head{0, 0};   // roi pixels
  cv::Point2d neck{0, 0};
  double head_len_px = 0;
};

HeadFit FitHead(const cv::Mat& body, const SkeletonParams& p) {
  HeadFit f;
  int top = -1;
  for (int r = 0; r < body.rows && top < 0; ++r)
    if (cv::countNonZero(body.row(r)) >= 2) top = r;
  if (top < 0) return f;
  f.top_row = top;
  double c = 0;
  int n = 0;
  for (int r = top; r < std::min(body.rows, top + 3); ++r) {
    const uint8_t* m = body.ptr<uint8_t>(r);
    for (int x = 0; x < body.cols; ++x)
      if (m[x]) { c += x; ++n; }
  }
  c /= std::max(n, 1);
  // Walk down the run under the head: widest (head), then narrowest (neck), then the widening.
  double w_max = 0, w_min = 1e9, sum_w = 0, sum_wr = 0, sum_wc = 0;
  int min_row = -1, neck_row = -1;
  double neck_col = c, min_col = c;
  const int max_rows = std::max(8, body.rows / 2);
  std::array<double, 3> hist{0, 0, 0};
  for (int r = top; r < std::min(body.rows, top + max_rows); ++r) {
    int l = 0, rr = 0;
    const int gap = std::max(3, static_cast<int>(0.5 * (w_max > 0 ? w_max : 6)));
    if (!RunAt(body, r, c, gap, &l, &rr)) break;
    const double w_raw = rr - l + 1;
    hist[static_cast<size_t>((r - top) % 3)] = w_raw;
    double w = w_raw;
    if (r - top >= 2) {  // median of the last three rows
      std::array<double, 3> h = hist;
      std::sort(h.begin(), h.end());
      w = h[1];
    }
    const double centre = 0.5 * (l + rr);
    if (w_min < 1e8 && w > p.neck_widen_ratio * w_min && w_min < 0.85 * w_max) {
      neck_row = r;
      neck_col = min_col;
      break;
    }
    if (w > w_max && min_row < 0) w_max = w;
    if (w_max > 0 && w < 0.95 * w_max && r - top >= 3 && w <= w_min) {
      w_min = w;
      min_row = r;
      min_col = centre;
    }
    if (min_row < 0 || r <= min_row) {  // the head blob: rows down to the narrowest
      sum_w += w_raw;
      sum_wr += w_raw * r;
      sum_wc += w_raw * centre;
    }
    c = 0.5 * c + 0.5 * centre;
  }
  if (neck_row < 0 || sum_w <= 0) return f;
  f.ok = true;
  f.neck = {neck_col, static_cast<double>(neck_row)};
  f.head = {sum_wc / sum_w, sum_wr / sum_w};
  f.head_len_px = neck_row - top;
  return f;
}

struct ArmFit {
  bool has_points = false;
  HandSide side = HandSide::kRight;
  double side_confidence = 0.5;
  std::vector<cv::Point> pts;  // roi pixels of the arm in front of the body (subsampled)
};

// The elbow of a two-link arm from shoulder S to wrist W that best fits the arm points.
// `free_space` scores an arm point against the depth image (0 = consistent, 1 = where the camera
// sees background or a surface well behind it).
template <typename FreeSpace>
cv::Point3d FitElbow(const cv::Point3d& s, const cv::Point3d& w, double upper, double fore,
                     const std::vector<cv::Point3d>& pts, const std::vector<double>& wts, int angles,
                     double side_sign, double free_space_weight, const FreeSpace& free_space,
                     double* residual) {
  const cv::Point3d sw = w - s;
  const double d = cv::norm(sw);
  *residual = 0;
  if (d < 1e-6) return s + cv::Point3d(0, upper, 0);
  const cv::Point3d u = sw * (1.0 / d);
  if (d >= upper + fore || d <= std::abs(upper - fore)) return s + u * upper;  // straight arm
  const double a = (upper * upper - fore * fore + d * d) / (2 * d);
  const double h = std::sqrt(std::max(0.0, upper * upper - a * a));
  // Basis of the circle's plane.
  cv::Point3d v1 = cv::Point3d(0, 1, 0) - u * u.y;
  if (cv::norm(v1) < 1e-6) v1 = cv::Point3d(1, 0, 0) - u * u.x;
  v1 *= 1.0 / cv::norm(v1);
  const cv::Point3d v2 = u.cross(v1);
  const auto seg_dist2 = [](const cv::Point3d& p, const cv::Point3d& a0, const cv::Point3d& b0) {
    const cv::Point3d ab = b0 - a0;
    const double t = std::clamp((p - a0).dot(ab) / std::max(ab.dot(ab), 1e-12), 0.0, 1.0);
    const cv::Point3d q = a0 + ab * t - p;
    return q.dot(q);
  };
  double wsum_all = 0;
  for (double x : wts) wsum_all += x;
  double best = 1e300, best_data = 0;
  cv::Point3d best_e = s + u * a + v1 * h;
  for (int i = 0; i < angles; ++i) {
    const double th = 2 * CV_PI * i / angles;
    const cv::Point3d e = s + u * a + (v1 * std::cos(th) + v2 * std::sin(th)) * h;
    double cost = 0;
    for (size_t k = 0; k < pts.size(); ++k)
      cost += wts[k] * std::min(seg_dist2(pts[k], s, e), seg_dist2(pts[k], e, w));
    cost /= std::max(wsum_all, 1e-12);
    cost += free_space_weight * (free_space(e) + free_space(0.5 * (s + e)) + free_space(0.5 * (e + w)));
    // A weak prior: elbows bend down and outwards (breaks ties when the arm is hardly seen).
    const cv::Point3d off = e - (s + u * a);
    cost -= 1e-4 * (off.y + 0.5 * side_sign * off.x) * (pts.empty() ? 1.0 : 0.0);
    if (cost < best) {
      best = cost;
      best_e = e;
      double data = 0;
      for (size_t k = 0; k < pts.size(); ++k)
        data += wts[k] * std::min(seg_dist2(pts[k], s, e), seg_dist2(pts[k], e, w));
      best_data = data / std::max(wsum_all, 1e-12);
    }
  }
  *residual = pts.empty() ? kNaN : std::sqrt(std::max(0.0, best_data));
  return best_e;
}

}  // namespace

std::string ToString(UpperBodySource source) {
  switch (source) {
    case UpperBodySource::kOff: return "off";
    case UpperBodySource::kDepth: return "depth";
    case UpperBodySource::kColor: return "color";
  }
  return "unknown";
}

std::optional<UpperBodySource> UpperBodySourceFromString(std::string_view name) {
  if (name == "off") return UpperBodySource::kOff;
  if (name == "depth") return UpperBodySource::kDepth;
  if (name == "color" || name == "colour") return UpperBodySource::kColor;
  return std::nullopt;
}

std::vector<std::string> SkeletonParams::Validate() const {
  std::vector<std::string> e;
  Range(e, "open_px", open_px, 0, 10);
  Range(e, "min_blob_px", min_blob_px, 0, 1e9);
  if (!(upper_body_scale_tolerance > 0 && upper_body_scale_tolerance < 1)) {
    std::ostringstream ss;
    ss << "upper_body_scale_tolerance must be in (0, 1) (got " << upper_body_scale_tolerance << ")";
    e.push_back(ss.str());
  }
  Positive(e, "min_person_height_m", min_person_height_m);
  Range(e, "upper_body_window_px", upper_body_window_px, 24, 400);
  Range(e, "upper_body_width_m", upper_body_width_m, 0.1, 2);
  Range(e, "render_span_m", render_span_m, 1e-3, 5);
  Range(e, "render_span_fraction", render_span_fraction, 1e-6, 5);
  Range(e, "front_m", front_m, 1e-3, 1);
  Range(e, "front_fraction", front_fraction, 1e-6, 1);
  Range(e, "back_m", back_m, 1e-3, 3);
  Range(e, "back_fraction", back_fraction, 1e-6, 3);
  Range(e, "neck_widen_ratio", neck_widen_ratio, 1.0001, 10);
  Range(e, "shoulder_drop_ratio", shoulder_drop_ratio, 0, 2);
  Range(e, "shoulder_half_width_ratio", shoulder_half_width_ratio, 1e-3, 3);
  Range(e, "torso_drop_ratio", torso_drop_ratio, 1e-3, 3);
  Range(e, "torso_dt_window_ratio", torso_dt_window_ratio, 0, 2);
  Range(e, "upper_extent_m", upper_extent_m, 1e-3, 3);
  Range(e, "upper_extent_fraction", upper_extent_fraction, 1e-3, 1);
  Range(e, "head_recover_m", head_recover_m, 0, 1);
  Range(e, "head_recover_fraction", head_recover_fraction, 0, 1);
  Range(e, "head_recover_band_m", head_recover_band_m, 1e-3, 1);
  Range(e, "head_recover_band_fraction", head_recover_band_fraction, 1e-6, 1);
  Range(e, "upper_arm_ratio", upper_arm_ratio, 1e-3, 3);
  Range(e, "forearm_ratio", forearm_ratio, 1e-3, 3);
  Range(e, "hand_drop_ratio", hand_drop_ratio, 0, 2);
  Range(e, "arm_radius_ratio", arm_radius_ratio, 0, 1);
  Positive(e, "min_head_m", min_head_m);
  if (!(max_head_m > min_head_m)) e.push_back("max_head_m must be > min_head_m");
  Range(e, "head_half_depth_m", head_half_depth_m, 0, 0.5);
  Range(e, "neck_half_depth_m", neck_half_depth_m, 0, 0.5);
  Range(e, "shoulder_half_depth_m", shoulder_half_depth_m, 0, 0.5);
  Range(e, "torso_half_depth_m", torso_half_depth_m, 0, 0.5);
  Range(e, "elbow_half_depth_m", elbow_half_depth_m, 0, 0.5);
  Range(e, "wrist_half_depth_m", wrist_half_depth_m, 0, 0.5);
  Range(e, "hand_half_depth_m", hand_half_depth_m, 0, 0.5);
  Range(e, "max_arm_points", max_arm_points, 10, 100000);
  Range(e, "free_space_weight_m2", free_space_weight_m2, 0, 1);
  Range(e, "free_space_slack_m", free_space_slack_m, 0, 1);
  Range(e, "elbow_fit_angles", elbow_fit_angles, 8, 3600);
  return e;
}

cv::Mat ExtendedDistanceTransform(const cv::Mat& dt, const cv::Mat& depth, double mu_depth) {
  const char* fn = "ExtendedDistanceTransform";
  internal::RequireType(dt, CV_32FC1, fn, "dt");
  internal::RequireType(depth, CV_16UC1, fn, "depth");
  internal::RequireSize(depth, dt.size(), fn, "depth", "dt's size");
  if (!(mu_depth > 0) || !std::isfinite(mu_depth)) {
    std::ostringstream ss;
    ss << fn << ": mu_depth must be > 0 (got " << mu_depth << ")";
    throw InvalidArgument(ss.str());
  }
  cv::Mat out(dt.size(), CV_32FC1);
  const double inv = 1.0 / mu_depth;
  for (int r = 0; r < dt.rows; ++r) {
    const float* t = dt.ptr<float>(r);
    const uint16_t* d = depth.ptr<uint16_t>(r);
    float* o = out.ptr<float>(r);
    for (int c = 0; c < dt.cols; ++c)
      o[c] = d[c] ? static_cast<float>(t[c] * (1.0 + std::abs(d[c] - mu_depth) * inv)) : t[c];
  }
  return out;
}

struct SkeletonEstimator::Impl {
  SkeletonParams params;
  std::shared_ptr<UpperBodyDetector> detector;
  mutable std::mutex detector_mutex;

  void Detect(const RgbdFrame& frame, const PersonView& v, const HeadFit& head, double ppm,
              Skeleton* sk) const;
  Skeleton EstimatePerson(const RgbdFrame& frame, const SegmentationResult& seg, const Person& person,
                          std::vector<HandAssignment>* hands) const;
};

// The upper-body detector on the region where the head and shoulders are expected.
void SkeletonEstimator::Impl::Detect(const RgbdFrame& frame, const PersonView& v, const HeadFit& head,
                                     double ppm, Skeleton* sk) const {
  const SkeletonParams& p = params;
  const double expected_w = v.metric && ppm > 0 ? p.upper_body_width_m * ppm : 2.0 * head.head_len_px;
  if (!(expected_w >= 8)) return;
  const double cx = v.roi.x + head.head.x;
  const double top = v.roi.y + head.top_row;
  const cv::Rect region(static_cast<int>(std::lround(cx - 0.9 * expected_w)),
                        static_cast<int>(std::lround(top - 0.25 * expected_w)),
                        static_cast<int>(std::lround(1.8 * expected_w)),
                        static_cast<int>(std::lround(1.3 * expected_w)));
  const double f = p.upper_body_window_px / expected_w;
  const cv::Size scaled(std::max(1, static_cast<int>(std::lround(region.width * f))),
                        std::max(1, static_cast<int>(std::lround(region.height * f))));
  cv::Mat grey;
  cv::Rect2d region_in_image;  // the region in the detector image's source coordinates
  if (p.upper_body == UpperBodySource::kDepth) {
    cv::Mat render(region.size(), CV_8UC1, cv::Scalar(0));
    const double span = v.metric ? p.render_span_m / v.unit_m : p.render_span_fraction * v.median_units;
    double near = 1e18;
    for (int r = 0; r < v.body.rows; ++r) {
      const uint8_t* m = v.mask.ptr<uint8_t>(r);
      const uint16_t* d = v.depth.ptr<uint16_t>(r);
      for (int c = 0; c < v.body.cols; ++c)
        if (m[c] && d[c]) near = std::min(near, static_cast<double>(d[c]));
    }
    const cv::Rect overlap = region & v.roi;
    for (int r = overlap.y; r < overlap.y + overlap.height; ++r) {
      const uint8_t* m = v.mask.ptr<uint8_t>(r - v.roi.y);
      const uint16_t* d = v.depth.ptr<uint16_t>(r - v.roi.y);
      uint8_t* o = render.ptr<uint8_t>(r - region.y);
      for (int c = overlap.x; c < overlap.x + overlap.width; ++c) {
        const int rc = c - v.roi.x;
        if (!m[rc] || !d[rc]) continue;
        o[c - region.x] = static_cast<uint8_t>(std::clamp(255.0 - 200.0 * (d[rc] - near) / span, 55.0, 255.0));
      }
    }
    cv::resize(render, grey, scaled, 0, 0, cv::INTER_AREA);
  } else {
    if (!frame.has_color()) return;
    cv::Rect2d cr;
    if (v.metric) {
      const double z = v.median_units * v.unit_m;
      const cv::Point2d a = Project(frame.calibration.color,
                                    Transform(frame.calibration.depth_to_color,
                                              BackProject(*v.k, region.x, region.y, z)));
      const cv::Point2d b = Project(frame.calibration.color,
                                    Transform(frame.calibration.depth_to_color,
                                              BackProject(*v.k, region.x + region.width,
                                                          region.y + region.height, z)));
      cr = cv::Rect2d(a, b);
    } else {
      const double sx = static_cast<double>(frame.color.cols) / frame.depth.cols;
      const double sy = static_cast<double>(frame.color.rows) / frame.depth.rows;
      cr = cv::Rect2d(region.x * sx, region.y * sy, region.width * sx, region.height * sy);
    }
    const cv::Rect crr(static_cast<int>(std::lround(cr.x)), static_cast<int>(std::lround(cr.y)),
                       std::max(1, static_cast<int>(std::lround(cr.width))),
                       std::max(1, static_cast<int>(std::lround(cr.height))));
    const cv::Rect ci = crr & cv::Rect(0, 0, frame.color.cols, frame.color.rows);
    if (ci.width < 4 || ci.height < 4) return;
    cv::Mat canvas(crr.size(), CV_8UC1, cv::Scalar(0));
    cv::Mat g;
    cv::cvtColor(frame.color(ci), g, cv::COLOR_BGR2GRAY);
    g.copyTo(canvas(ci - crr.tl()));
    cv::resize(canvas, grey, scaled, 0, 0, cv::INTER_AREA);
  }
  const double tol = p.upper_body_scale_tolerance;
  const auto box = [](double w) { return cv::Size(static_cast<int>(std::lround(w)), static_cast<int>(std::lround(w * 18.0 / 22.0))); };
  std::vector<cv::Rect> found;
  {
    std::lock_guard<std::mutex> lock(detector_mutex);
    found = detector->Detect(grey, box((1 - tol) * p.upper_body_window_px),
                             box((1 + tol) * p.upper_body_window_px));
  }
  // The detection nearest the expected head-and-shoulders box.
  const cv::Point2d expect(0.9 * expected_w * f, (0.25 + 0.4) * expected_w * f);
  double best = 1e18;
  for (const cv::Rect& r : found) {
    const cv::Point2d c(r.x + 0.5 * r.width, r.y + 0.5 * r.height);
    const double dist = cv::norm(c - expect);
    if (dist > 0.5 * p.upper_body_window_px || dist >= best) continue;
    best = dist;
    sk->upper_body_detected = true;
    sk->upper_body_px = cv::Rect(static_cast<int>(std::lround(region.x + r.x / f)),
                                 static_cast<int>(std::lround(region.y + r.y / f)),
                                 static_cast<int>(std::lround(r.width / f)),
                                 static_cast<int>(std::lround(r.height / f)));
  }
}

Skeleton SkeletonEstimator::Impl::EstimatePerson(const RgbdFrame& frame, const SegmentationResult& seg,
                                                 const Person& person,
                                                 std::vector<HandAssignment>* hands) const {
  const SkeletonParams& p = params;
  Skeleton sk;
  sk.person_id = person.id;
  PersonView v;
  v.roi = person.bbox_px;
  v.metric = frame.depth_unit_m > 0;
  v.unit_m = frame.depth_unit_m;
  v.k = &frame.calibration.depth;
  v.median_units = person.depth_units > 0
                       ? person.depth_units
                       : RobustDepth(frame.depth(v.roi), person.mask, {v.roi.width / 2.0, v.roi.height / 2.0}, 10);
  if (v.median_units <= 0) return sk;
  if (v.metric && v.roi.height * v.median_units * v.unit_m / v.k->fy < p.min_person_height_m) return sk;
  // Only the upper body: from the top of the person down to below the hanging hands.
  int top = 0;
  while (top < person.mask.rows && cv::countNonZero(person.mask.row(top)) == 0) ++top;
  const double extent_px = v.metric ? p.upper_extent_m * v.k->fy / (v.median_units * v.unit_m)
                                    : p.upper_extent_fraction * v.roi.height;
  v.roi.height = std::clamp(static_cast<int>(std::lround(top + extent_px)), 1, v.roi.height);
  cv::Mat raw = person.mask.rowRange(0, v.roi.height);
  // A head the segmentation cut off (a raised arm across the neck makes it a layer of its own): the
  // unlabelled pixels above the person at its depth that connect to it are taken back.
  const int up = static_cast<int>(std::lround(v.metric ? p.head_recover_m * v.k->fy / (v.median_units * v.unit_m)
                                                       : p.head_recover_fraction * person.bbox_px.height));
  if (up > 0 && !seg.person_labels.empty() && v.roi.y + top > 0) {
    const int new_y = std::max(0, v.roi.y + top - up);
    const cv::Rect ext(v.roi.x, new_y, v.roi.width, v.roi.y + v.roi.height - new_y);
    cv::Mat m(ext.size(), CV_8UC1, cv::Scalar(0));
    raw.copyTo(m(cv::Rect(0, v.roi.y - new_y, v.roi.width, v.roi.height)));
    const double band = v.metric ? p.head_recover_band_m / v.unit_m : p.head_recover_band_fraction * v.median_units;
    const int cand_end = std::min(ext.height, v.roi.y + top + up - new_y);
    for (int r = 0; r < cand_end; ++r) {
      const uint8_t* l = seg.person_labels.ptr<uint8_t>(r + new_y) + ext.x;
      const uint16_t* d = frame.depth.ptr<uint16_t>(r + new_y) + ext.x;
      uint8_t* o = m.ptr<uint8_t>(r);
      for (int c = 0; c < ext.width; ++c)
        if (!l[c] && d[c] && std::abs(d[c] - v.median_units) <= band) o[c] = 255;
    }
    cv::Mat labels;
    const int n = cv::connectedComponents(m, labels, 8, CV_32S);
    std::vector<uint8_t> keep(static_cast<size_t>(n), 0);
    for (int r = v.roi.y - new_y; r < ext.height; ++r) {
      const uint8_t* o = raw.ptr<uint8_t>(r - (v.roi.y - new_y));
      const int* l = labels.ptr<int>(r);
      for (int c = 0; c < ext.width; ++c)
        if (o[c]) keep[static_cast<size_t>(l[c])] = 1;
    }
    for (int r = 0; r < ext.height; ++r) {
      uint8_t* o = m.ptr<uint8_t>(r);
      const int* l = labels.ptr<int>(r);
      for (int c = 0; c < ext.width; ++c) o[c] = keep[static_cast<size_t>(l[c])] ? o[c] : 0;
    }
    raw = m;
    v.roi = ext;
  }
  v.depth = frame.depth(v.roi);
  v.mask = CleanMask(raw, p);
  const double front = v.metric ? p.front_m / v.unit_m : p.front_fraction * v.median_units;
  const double back = v.metric ? p.back_m / v.unit_m : p.back_fraction * v.median_units;
  // Hands of this person, in roi coordinates.
  std::vector<size_t> my_hands;
  cv::Mat hand_px(v.roi.size(), CV_8UC1, cv::Scalar(0));
  for (size_t i = 0; i < seg.hands.size(); ++i) {
    const HandObservation& h = seg.hands[i];
    if (h.person_id != person.id) continue;
    my_hands.push_back(i);
    const cv::Rect o = h.bbox_px & v.roi;
    if (o.area() == 0) continue;
    cv::Mat dst = hand_px(o - v.roi.tl());
    const cv::Mat src = h.mask(o - h.bbox_px.tl());
    cv::bitwise_or(dst, src, dst);
  }
  // Body (head and trunk) and front (arms reaching forward) masks.
  v.body = cv::Mat(v.roi.size(), CV_8UC1, cv::Scalar(0));
  cv::Mat front_mask(v.roi.size(), CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < v.roi.height; ++r) {
    const uint8_t* m = v.mask.ptr<uint8_t>(r);
    const uint8_t* hm = hand_px.ptr<uint8_t>(r);
    const uint16_t* d = v.depth.ptr<uint16_t>(r);
    uint8_t* b = v.body.ptr<uint8_t>(r);
    uint8_t* fm = front_mask.ptr<uint8_t>(r);
    for (int c = 0; c < v.roi.width; ++c) {
      if (!m[c] || !d[c] || hm[c]) continue;
      if (d[c] < v.median_units - front) fm[c] = 255;
      else if (d[c] <= v.median_units + back) b[c] = 255;
    }
  }
  if (p.open_px > 0) {
    const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3));
    cv::morphologyEx(v.body, v.body, cv::MORPH_OPEN, kernel);
  }
  const double z_m = v.metric ? v.median_units * v.unit_m : kNaN;
  const double ppm = v.metric ? v.k->fy / z_m : 0;  // pixels per metre at the person
  HeadFit head = FitHead(v.body, p);
  double conf = 0.5;
  if (head.ok && v.metric) {
    const double hl_m = head.head_len_px / ppm;
    if (hl_m < p.min_head_m || hl_m > p.max_head_m) head.ok = false;
  }
  if (!head.ok) {
    // Proportions of a standing adult from the mask's top (5.9 head lengths tall).
    head.head_len_px = v.metric ? 0.295 * ppm : v.roi.height / 5.9;
    double c = 0;
    int n = 0;
    for (int r = head.top_row; r < std::min(v.body.rows, head.top_row + 3); ++r)
      for (int x = 0; x < v.body.cols; ++x)
        if (v.body.at<uint8_t>(r, x)) { c += x; ++n; }
    c = n ? c / n : v.roi.width / 2.0;
    head.neck = {c, head.top_row + head.head_len_px};
    head.head = {c, head.top_row + 0.46 * head.head_len_px};
    conf = 0.2;
  } else {
    conf = 0.8;
  }
  const double hl = head.head_len_px;
  const int win = std::max(2, static_cast<int>(std::lround(0.08 * hl)));
  // Depth of a joint's surface: the median over `m` near it, then over a wider window (a hole or an
  // arm in front), then `fallback`.
  const auto depth_at = [&](cv::Point2d at, const cv::Mat& m, double fallback = 0) {
    double d = RobustDepth(v.depth, m, at, win);
    if (d <= 0) d = RobustDepth(v.depth, m, at, 3 * win);
    if (d <= 0 && fallback <= 0) d = RobustDepth(v.depth, v.mask, at, 2 * win);
    return d > 0 ? d : (fallback > 0 ? fallback : v.median_units);
  };
  const double jc = head.ok ? 0.9 : 0.3;
  sk[BodyJoint::kHead] = MakeJoint(v, head.head, depth_at(head.head, v.body), p.head_half_depth_m, jc);
  const double neck_units = depth_at(head.neck, v.body);
  sk[BodyJoint::kNeck] = MakeJoint(v, head.neck, neck_units, p.neck_half_depth_m, jc);
  // Shoulders: the person's left is the camera's +x.
  const double sh_row = head.neck.y + p.shoulder_drop_ratio * hl;
  for (int side = 0; side < 2; ++side) {
    const double sign = side == 0 ? 1.0 : -1.0;
    const cv::Point2d at(head.neck.x + sign * p.shoulder_half_width_ratio * hl, sh_row);
    sk[side == 0 ? BodyJoint::kLeftShoulder : BodyJoint::kRightShoulder] =
        MakeJoint(v, at, depth_at(at, v.body, neck_units), p.shoulder_half_depth_m, jc * 0.9);
  }
  // Torso centre: the distance transform's maximum in the trunk.
  cv::Mat dt;
  cv::distanceTransform(v.body, dt, cv::DIST_L2, 3);
  cv::Point2d torso(head.neck.x, head.neck.y + p.torso_drop_ratio * hl);
  {
    const double w = p.torso_dt_window_ratio * hl;
    const cv::Rect win_rect = cv::Rect(static_cast<int>(std::lround(torso.x - w)), static_cast<int>(std::lround(torso.y - w)),
                                       static_cast<int>(2 * w) + 1, static_cast<int>(2 * w) + 1) &
                              cv::Rect(0, 0, dt.cols, dt.rows);
    if (w > 0 && win_rect.area() > 0) {
      double mx = 0;
      cv::Point loc;
      cv::minMaxLoc(dt(win_rect), nullptr, &mx, nullptr, &loc);
      if (mx > 0) torso = {static_cast<double>(loc.x + win_rect.x), static_cast<double>(loc.y + win_rect.y)};
    }
  }
  const double torso_units = depth_at(torso, v.body, neck_units);
  sk[BodyJoint::kTorso] = MakeJoint(v, torso, torso_units, p.torso_half_depth_m, jc);

  // The thesis's EDT of the whole person mask, mu = torso centre: weights of the arm fit.
  cv::Mat dt_all;
  cv::distanceTransform(v.mask, dt_all, cv::DIST_L2, 3);
  const cv::Mat edt = ExtendedDistanceTransform(dt_all, v.depth, torso_units);

  // Arms in front of the body, one component per arm.
  cv::Mat arm_labels;
  const int n_arm = cv::connectedComponents(front_mask, arm_labels, 8, CV_32S);
  struct HandArm {
    size_t hand = 0;
    cv::Point2d wrist{0, 0};  // roi px
    cv::Point2d palm{0, 0};
    int label = 0;
    HandSide side = HandSide::kRight;
    double side_conf = 0.5;
  };
  std::vector<HandArm> arms;
  const cv::Point2d sh_px[2] = {{head.neck.x + p.shoulder_half_width_ratio * hl, sh_row},
                                {head.neck.x - p.shoulder_half_width_ratio * hl, sh_row}};
  for (size_t hi : my_hands) {
    const HandObservation& h = seg.hands[hi];
    HandArm a;
    a.hand = hi;
    a.wrist = 0.5 * (h.wrist_a_px + h.wrist_b_px) - cv::Point2d(v.roi.tl());
    a.palm = h.palm_center_px - cv::Point2d(v.roi.tl());
    // The arm component next to the wrist.
    std::vector<int> votes(static_cast<size_t>(n_arm), 0);
    const int rad = std::max(4, static_cast<int>(std::lround(h.palm_radius_px)));
    const int r0 = static_cast<int>(std::lround(a.wrist.y)), c0 = static_cast<int>(std::lround(a.wrist.x));
    for (int r = std::max(0, r0 - rad); r <= std::min(v.roi.height - 1, r0 + rad); ++r) {
      const int* l = arm_labels.ptr<int>(r);
      for (int c = std::max(0, c0 - rad); c <= std::min(v.roi.width - 1, c0 + rad); ++c)
        if (l[c] > 0) ++votes[static_cast<size_t>(l[c])];
    }
    const auto it = std::max_element(votes.begin(), votes.end());
    a.label = (it != votes.end() && *it > 0) ? static_cast<int>(it - votes.begin()) : 0;
    // Side: the shoulder nearer the arm's far end; else the side of the torso centre.
    const HandSide by_torso = a.palm.x > torso.x ? HandSide::kLeft : HandSide::kRight;
    a.side = by_torso;
    a.side_conf = 0.6;
    if (a.label > 0) {
      double far = -1;
      cv::Point2d far_pt = a.wrist;
      for (int r = 0; r < v.roi.height; ++r) {
        const int* l = arm_labels.ptr<int>(r);
        for (int c = 0; c < v.roi.width; ++c) {
          if (l[c] != a.label) continue;
          const double dd = std::hypot(c - a.palm.x, r - a.palm.y);
          if (dd > far) { far = dd; far_pt = {static_cast<double>(c), static_cast<double>(r)}; }
        }
      }
      const double dl = cv::norm(far_pt - sh_px[0]), dr = cv::norm(far_pt - sh_px[1]);
      const HandSide by_arm = dl < dr ? HandSide::kLeft : HandSide::kRight;
      a.side = by_arm;
      a.side_conf = by_arm == by_torso ? 0.95 : 0.7;
    }
    arms.push_back(a);
  }
  // Two hands on one side: when one lies on the other side of the torso it moves there; when both
  // lie on that side (a false second hand on the same arm), both keep it and the one farther from the
  // shoulder, the arm's end, gives the arm's joints.
  if (arms.size() == 2 && arms[0].side == arms[1].side) {
    const HandSide s = arms[0].side;
    const HandSide other = s == HandSide::kLeft ? HandSide::kRight : HandSide::kLeft;
    const auto torso_side = [&](const HandArm& a) { return a.palm.x > torso.x ? HandSide::kLeft : HandSide::kRight; };
    const bool a_other = torso_side(arms[0]) != s, b_other = torso_side(arms[1]) != s;
    if (a_other != b_other) {
      HandArm& moved = a_other ? arms[0] : arms[1];
      moved.side = other;
      moved.side_conf = 0.5;
    } else {
      const cv::Point2d shp = sh_px[s == HandSide::kLeft ? 0 : 1];
      if (cv::norm(arms[0].palm - shp) < cv::norm(arms[1].palm - shp)) std::swap(arms[0], arms[1]);
      arms[1].side_conf = 0.3;
    }
  }
  bool side_done[2] = {false, false};
  for (HandArm& a : arms) {
    const HandObservation& h = seg.hands[a.hand];
    const int si = a.side == HandSide::kLeft ? 0 : 1;
    if (side_done[si]) {  // a second hand on an arm already fitted
      HandAssignment& out = (*hands)[a.hand];
      out.person_id = person.id;
      out.side = a.side;
      out.confidence = a.side_conf;
      sk.hand_ids.push_back(h.id);
      continue;
    }
    side_done[si] = true;
    const BodyJoint jsh = si == 0 ? BodyJoint::kLeftShoulder : BodyJoint::kRightShoulder;
    const BodyJoint jel = si == 0 ? BodyJoint::kLeftElbow : BodyJoint::kRightElbow;
    const BodyJoint jwr = si == 0 ? BodyJoint::kLeftWrist : BodyJoint::kRightWrist;
    const BodyJoint jha = si == 0 ? BodyJoint::kLeftHand : BodyJoint::kRightHand;
    // Hand and wrist.
    const double hand_units = RobustDepth(v.depth, hand_px, a.palm, win);
    if (v.metric && std::isfinite(h.palm_center_m.z)) {
      const cv::Point3d s = h.palm_center_m;
      sk[jha] = JointFromPoint(v, s + s * (p.hand_half_depth_m / cv::norm(s)), 0.95);
    } else {
      sk[jha] = MakeJoint(v, a.palm, hand_units > 0 ? hand_units : v.median_units, p.hand_half_depth_m, 0.95);
    }
    const double near = hand_units > 0 ? hand_units : (v.metric ? h.mean_depth_m / v.unit_m : h.mean_depth_units);
    double wrist_units = RobustDepth(v.depth, v.mask, a.wrist, win, near, v.metric ? 0.08 / v.unit_m : front);
    if (wrist_units <= 0) wrist_units = near;
    sk[jwr] = MakeJoint(v, a.wrist, wrist_units, p.wrist_half_depth_m, h.wrist_found ? 0.85 : 0.6);
    // Arm points (subsampled), their EDT weights.
    std::vector<cv::Point> pts;
    if (a.label > 0) {
      int count = 0;
      for (int r = 0; r < v.roi.height; ++r) {
        const int* l = arm_labels.ptr<int>(r);
        for (int c = 0; c < v.roi.width; ++c) count += l[c] == a.label;
      }
      const int stride = std::max(1, count / p.max_arm_points);
      int n = 0;
      for (int r = 0; r < v.roi.height; ++r) {
        const int* l = arm_labels.ptr<int>(r);
        for (int c = 0; c < v.roi.width; ++c)
          if (l[c] == a.label && (n++ % stride) == 0) pts.emplace_back(c, r);
      }
    }
    double elbow_conf = pts.size() >= 10 ? 0.8 : 0.4;
    if (v.metric && sk[jsh].found() && sk[jwr].found()) {
      std::vector<cv::Point3d> p3;
      std::vector<double> wts;
      p3.reserve(pts.size());
      wts.reserve(pts.size());
      for (const cv::Point& q : pts) {
        const uint16_t d = v.depth.at<uint16_t>(q);
        const cv::Point3d s = BackProject(*v.k, q.x + v.roi.x, q.y + v.roi.y, d * v.unit_m);
        p3.push_back(s + s * (p.elbow_half_depth_m / cv::norm(s)));
        wts.push_back(1.0 + edt.at<float>(q));
      }
      const double hl_m = hl / ppm;
      double residual = 0;
      const double slack_units = p.free_space_slack_m / v.unit_m;
      const auto free_space = [&](const cv::Point3d& q) {
        const cv::Point2d px = Project(*v.k, q) - cv::Point2d(v.roi.tl());
        const int c = static_cast<int>(std::lround(px.x)), r = static_cast<int>(std::lround(px.y));
        if (r < 0 || c < 0 || r >= v.roi.height || c >= v.roi.width) return 1.0;
        if (!v.mask.at<uint8_t>(r, c)) return 1.0;
        const uint16_t d = v.depth.at<uint16_t>(r, c);
        return d && d > q.z / v.unit_m + slack_units ? 1.0 : 0.0;
      };
      const cv::Point3d e = FitElbow(sk[jsh].m, sk[jwr].m, p.upper_arm_ratio * hl_m, p.forearm_ratio * hl_m, p3,
                                     wts, p.elbow_fit_angles, si == 0 ? 1.0 : -1.0, p.free_space_weight_m2,
                                     free_space, &residual);
      if (std::isfinite(residual) && residual > 0.08) elbow_conf *= 0.5;
      sk[jel] = JointFromPoint(v, e, elbow_conf);
    } else {
      // Pixels only: the arm pixel farthest from the shoulder-wrist line.
      const cv::Point2d s = sk[jsh].px - cv::Point2d(v.roi.tl()), w = a.wrist;
      cv::Point2d best = 0.5 * (s + w);
      double far = -1;
      const cv::Point2d sw = w - s;
      const double len = std::max(cv::norm(sw), 1e-9);
      for (const cv::Point& q : pts) {
        const double dd = std::abs(sw.x * (q.y - s.y) - sw.y * (q.x - s.x)) / len;
        if (dd > far) { far = dd; best = cv::Point2d(q); }
      }
      sk[jel] = MakeJoint(v, best, depth_at(best, v.mask), p.elbow_half_depth_m, elbow_conf * 0.7);
    }
    HandAssignment& out = (*hands)[a.hand];
    out.person_id = person.id;
    out.side = a.side;
    out.confidence = a.side_conf;
    if (v.metric && sk[jel].found() && sk[jha].found()) {
      const cv::Point3d dvec = sk[jha].m - sk[jel].m;
      const double n = cv::norm(dvec);
      if (n > 1e-6) out.arm_direction = cv::Vec3d(dvec.x / n, dvec.y / n, dvec.z / n);
    }
    sk.hand_ids.push_back(h.id);
  }
  // Hands left without a side (a third hand on one person) still belong to the person.
  for (const HandArm& a : arms) {
    HandAssignment& out = (*hands)[a.hand];
    if (out.person_id == 0) {
      out.person_id = person.id;
      out.side = a.side;
      out.confidence = 0.3;
      sk.hand_ids.push_back(seg.hands[a.hand].id);
    }
  }
  // Hanging arms: down beside the trunk, the centre a radius inside the silhouette's edge.
  for (int si = 0; si < 2; ++si) {
    if (side_done[si]) continue;
    const double sign = si == 0 ? 1.0 : -1.0;
    const JointEstimate& sh = sk[si == 0 ? BodyJoint::kLeftShoulder : BodyJoint::kRightShoulder];
    const cv::Point2d s = sh.px - cv::Point2d(v.roi.tl());
    const double upper_px = p.upper_arm_ratio * hl, fore_px = p.forearm_ratio * hl;
    const cv::Point2d prior[3] = {{s.x + sign * 0.135 * hl, s.y + upper_px},
                                  {s.x + sign * 0.17 * hl, s.y + upper_px + fore_px},
                                  {s.x + sign * 0.17 * hl, s.y + upper_px + fore_px + p.hand_drop_ratio * hl}};
    const BodyJoint js[3] = {si == 0 ? BodyJoint::kLeftElbow : BodyJoint::kRightElbow,
                             si == 0 ? BodyJoint::kLeftWrist : BodyJoint::kRightWrist,
                             si == 0 ? BodyJoint::kLeftHand : BodyJoint::kRightHand};
    const double half[3] = {p.elbow_half_depth_m, p.wrist_half_depth_m, 0.03};
    for (int k = 0; k < 3; ++k) {
      cv::Point2d at = prior[k];
      const int r = static_cast<int>(std::lround(at.y));
      if (r >= 0 && r < v.roi.height) {
        // The outermost silhouette pixel on this side within half a head length of the prior.
        const uint8_t* m = v.mask.ptr<uint8_t>(r);
        const int lo = std::max(0, static_cast<int>(at.x - 0.6 * hl));
        const int hi = std::min(v.roi.width - 1, static_cast<int>(at.x + 0.6 * hl));
        int edge = -1;
        if (sign > 0) {
          for (int c = hi; c >= lo && edge < 0; --c) if (m[c]) edge = c;
        } else {
          for (int c = lo; c <= hi && edge < 0; ++c) if (m[c]) edge = c;
        }
        if (edge >= 0) at.x = edge - sign * p.arm_radius_ratio * hl * (k == 2 ? 0.9 : (k == 1 ? 0.6 : 1.0));
      }
      sk[js[k]] = MakeJoint(v, at, depth_at(at, v.mask), half[k], 0.4);
    }
  }
  sk.confidence = conf;
  if (p.upper_body != UpperBodySource::kOff && detector) {
    Detect(frame, v, head, ppm, &sk);
    sk.confidence = std::min(1.0, sk.confidence + (sk.upper_body_detected ? 0.2 : 0.0));
  }
  if (!person.full_size) sk.confidence *= 0.5;
  return sk;
}

SkeletonEstimator::SkeletonEstimator(const SkeletonParams& params, std::shared_ptr<UpperBodyDetector> detector)
    : impl_(std::make_unique<Impl>()) {
  ThrowIfInvalid(params.Validate(), "SkeletonEstimator");
  if (params.upper_body != UpperBodySource::kOff && !detector) {
    throw InvalidArgument("SkeletonEstimator: upper_body = " + ToString(params.upper_body) +
                          " needs a detector (LoadHaarUpperBodyDetector), got none");
  }
  impl_->params = params;
  impl_->detector = std::move(detector);
}

SkeletonEstimator::~SkeletonEstimator() = default;
SkeletonEstimator::SkeletonEstimator(SkeletonEstimator&&) noexcept = default;
SkeletonEstimator& SkeletonEstimator::operator=(SkeletonEstimator&&) noexcept = default;

const SkeletonParams& SkeletonEstimator::params() const { return impl_->params; }

SkeletonResult SkeletonEstimator::Estimate(const RgbdFrame& frame, const SegmentationResult& seg) const {
  const char* fn = "SkeletonEstimator::Estimate";
  internal::RequireType(frame.depth, CV_16UC1, fn, "frame.depth");
  internal::RequireSize(frame.depth, frame.calibration.depth.size(), fn, "frame.depth",
                        "frame.calibration.depth");
  if (!seg.person_labels.empty()) {
    internal::RequireType(seg.person_labels, CV_8UC1, fn, "seg.person_labels");
    internal::RequireSize(seg.person_labels, frame.depth.size(), fn, "seg.person_labels", "frame.depth");
  }
  const cv::Rect image(0, 0, frame.depth.cols, frame.depth.rows);
  for (const Person& person : seg.people) {
    const std::string what = "seg.people[id " + std::to_string(person.id) + "]";
    if ((person.bbox_px & image) != person.bbox_px || person.bbox_px.area() == 0) {
      throw InvalidArgument(std::string(fn) + ": " + what + ".bbox_px must lie inside the " +
                            internal::SizeString(frame.depth.size()) + " depth image");
    }
    internal::RequireType(person.mask, CV_8UC1, fn, (what + ".mask").c_str());
    internal::RequireSize(person.mask, person.bbox_px.size(), fn, (what + ".mask").c_str(), "its bbox_px");
  }
  for (const HandObservation& h : seg.hands) {
    const std::string what = "seg.hands[id " + std::to_string(h.id) + "]";
    if ((h.bbox_px & image) != h.bbox_px || h.bbox_px.area() == 0) {
      throw InvalidArgument(std::string(fn) + ": " + what + ".bbox_px must lie inside the " +
                            internal::SizeString(frame.depth.size()) + " depth image");
    }
    internal::RequireType(h.mask, CV_8UC1, fn, (what + ".mask").c_str());
    internal::RequireSize(h.mask, h.bbox_px.size(), fn, (what + ".mask").c_str(), "its bbox_px");
  }
  SkeletonResult out;
  out.hands.resize(seg.hands.size());
  for (size_t i = 0; i < seg.hands.size(); ++i) out.hands[i].hand_id = seg.hands[i].id;
  for (const Person& person : seg.people) {
    Skeleton sk = impl_->EstimatePerson(frame, seg, person, &out.hands);
    if (sk.confidence > 0) out.skeletons.push_back(std::move(sk));
  }
  // Hands whose person got no skeleton: the person under the palm, if it has one.
  for (size_t i = 0; i < seg.hands.size(); ++i) {
    HandAssignment& a = out.hands[i];
    if (a.person_id != 0) continue;
    const HandObservation& h = seg.hands[i];
    int pid = h.person_id;
    if (pid == 0 && !seg.person_labels.empty()) {
      const cv::Point c(static_cast<int>(std::lround(h.palm_center_px.x)),
                        static_cast<int>(std::lround(h.palm_center_px.y)));
      if (image.contains(c)) pid = seg.person_labels.at<uint8_t>(c);
    }
    for (Skeleton& sk : out.skeletons) {
      if (sk.person_id != pid) continue;
      a.person_id = pid;
      a.confidence = 0.3;
      const JointEstimate& t = sk[BodyJoint::kTorso];
      a.side = h.palm_center_px.x > t.px.x ? HandSide::kLeft : HandSide::kRight;
      sk.hand_ids.push_back(h.id);
    }
  }
  return out;
}

}  // namespace rgbdhand
