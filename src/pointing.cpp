#include "rgbdhand/pointing.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "internal/kernels.h"
#include "rgbdhand/error.h"

namespace rgbdhand {

namespace {

void RequireMetricDepth(const cv::Mat& depth, double depth_unit_m, const CameraIntrinsics& k, const char* function) {
  internal::RequireType(depth, CV_16UC1, function, "depth");
  if (!(depth_unit_m > 0)) {
    throw InvalidArgument(std::string(function) + ": depth_unit_m must be > 0 (metric depth; got " +
                          std::to_string(depth_unit_m) + ")");
  }
  if (k.width != depth.cols || k.height != depth.rows) {
    throw InvalidArgument(std::string(function) + ": the intrinsics are for " +
                          internal::SizeString({k.width, k.height}) + " but depth is " +
                          internal::SizeString(depth.size()));
  }
}

cv::Vec3d Unit(const cv::Vec3d& v) {
  const double n = cv::norm(v);
  return n > 0 ? v / n : cv::Vec3d(0, 0, 1);
}

cv::Vec3d ToVec(const cv::Point3d& p) { return {p.x, p.y, p.z}; }
cv::Point3d ToPoint(const cv::Vec3d& v) { return {v[0], v[1], v[2]}; }

PointingEstimate Finish(PointingEstimate e, const CameraIntrinsics& k) {
  e.found = true;
  e.tip_px = e.origin_m.z > 0 ? Project(k, e.origin_m) : cv::Point2d(0, 0);
  return e;
}

/// At most `max_points` evenly spread points of `points` (a near finger has hundreds of points,
/// and a line needs far fewer).
void SpreadInPlace(std::vector<cv::Point3f>& points, size_t max_points) {
  if (points.size() <= max_points) return;
  const size_t stride = (points.size() + max_points - 1) / max_points;
  size_t w = 0;
  for (size_t i = 0; i < points.size(); i += stride) points[w++] = points[i];
  points.resize(w);
}

/// cv::fitLine on at most `max_points` evenly spread points of `points`.
cv::Vec6f FitLineSpread(const std::vector<cv::Point3f>& points, size_t max_points, int dist) {
  cv::Vec6f line;
  if (points.size() <= max_points) {
    cv::fitLine(points, line, dist, 0, 0.01, 0.01);
  } else {
    std::vector<cv::Point3f> spread = points;
    SpreadInPlace(spread, max_points);
    cv::fitLine(spread, line, dist, 0, 0.01, 0.01);
  }
  return line;
}

/// Which of a hand's points are its own: within hand_reach_m of the palm centre in 3D (metric hands;
/// otherwise all). The mask's closing and hole filling take in mixed pixels, which on a far finger
/// are often most of its pixels and metres behind it.
struct HandReach {
  bool on = false;
  cv::Vec3d palm{0, 0, 0};
  double radius = 0;
  bool Contains(const cv::Vec3d& p) const {
    const cv::Vec3d off = p - palm;
    return !on || off.dot(off) <= radius * radius;
  }
  /// The reach's depth extent in depth units, [1, 65535] when off. (The fingertip's depth window
  /// takes this slab, not the sphere: a fingertip can lie just beyond the sphere, and the tip the
  /// ray starts from is the contour's, whatever the reach.)
  std::pair<uint16_t, uint16_t> DepthUnits(double unit) const {
    if (!on) return {1, 65535};
    const auto Units = [&](double z) { return static_cast<uint16_t>(std::clamp(std::lround(z / unit), 1L, 65535L)); };
    return {Units(palm[2] - radius), Units(palm[2] + radius)};
  }
};

/// Median depth (units) of the hand's pixels in a (2 r + 1)^2 window around p whose depth lies in
/// [lo, hi] (0 = no reading, never taken).
double MedianHandDepth(const cv::Mat& depth, const HandObservation& hand, cv::Point p, int r, uint16_t lo, uint16_t hi) {
  std::vector<uint16_t> v;
  const cv::Rect window = cv::Rect(p.x - r, p.y - r, 2 * r + 1, 2 * r + 1) & hand.bbox_px &
                          cv::Rect(0, 0, depth.cols, depth.rows);
  for (int y = window.y; y < window.br().y; ++y) {
    const uint16_t* d = depth.ptr<uint16_t>(y);
    const uint8_t* m = hand.mask.ptr<uint8_t>(y - hand.bbox_px.y);
    for (int x = window.x; x < window.br().x; ++x) {
      if (d[x] && d[x] >= lo && d[x] <= hi && m[x - hand.bbox_px.x]) v.push_back(d[x]);
    }
  }
  if (v.empty()) return 0;
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

std::string ToString(PointingMethod method) {
  switch (method) {
    case PointingMethod::kExtremityCount: return "extremity";
    case PointingMethod::kProjectionHistogram: return "histogram";
    case PointingMethod::kFingerLine: return "finger";
  }
  return "finger";
}

std::optional<PointingMethod> PointingMethodFromString(std::string_view name) {
  for (PointingMethod m : {PointingMethod::kExtremityCount, PointingMethod::kProjectionHistogram,
                           PointingMethod::kFingerLine}) {
    if (name == ToString(m)) return m;
  }
  return std::nullopt;
}

std::vector<std::string> PointingMethodNames() { return {"extremity", "histogram", "finger"}; }

std::vector<std::string> PointingParams::Validate() const {
  std::vector<std::string> e;
  if (!(extremity_radius_weight > 0 && extremity_radius_weight <= 4)) {
    e.push_back("extremity_radius_weight must be in (0, 4] (got " + std::to_string(extremity_radius_weight) + ")");
  }
  if (histogram_bins < 2 || histogram_bins > 64) {
    e.push_back("histogram_bins must be in 2..64 (got " + std::to_string(histogram_bins) + ")");
  }
  if (max_points < 10) e.push_back("max_points must be >= 10 (got " + std::to_string(max_points) + ")");
  if (!(finger_length_m > 0 && finger_length_m <= 0.3)) {
    e.push_back("finger_length_m must be in (0, 0.3] (got " + std::to_string(finger_length_m) + ")");
  }
  if (!(finger_exclusion_palm_radii >= 0 && finger_exclusion_palm_radii <= 5)) {
    e.push_back("finger_exclusion_palm_radii must be in [0, 5] (got " + std::to_string(finger_exclusion_palm_radii) + ")");
  }
  if (!(finger_halfwidth_palm_radii > 0)) {
    e.push_back("finger_halfwidth_palm_radii must be > 0 (got " + std::to_string(finger_halfwidth_palm_radii) + ")");
  }
  if (min_finger_points < 3) e.push_back("min_finger_points must be >= 3 (got " + std::to_string(min_finger_points) + ")");
  if (!(finger_radius_m > 0 && finger_radius_m <= 0.05)) {
    e.push_back("finger_radius_m must be in (0, 0.05] (got " + std::to_string(finger_radius_m) + ")");
  }
  if (!(finger_fit_length_m > 0 && finger_fit_length_m <= 0.2)) {
    e.push_back("finger_fit_length_m must be in (0, 0.2] (got " + std::to_string(finger_fit_length_m) + ")");
  }
  if (!(hand_reach_m >= 0.05 && hand_reach_m <= 0.5)) {
    e.push_back("hand_reach_m must be in [0.05, 0.5] (got " + std::to_string(hand_reach_m) + ")");
  }
  if (!(max_tip_depth_jump_m > 0)) {
    e.push_back("max_tip_depth_jump_m must be > 0 (got " + std::to_string(max_tip_depth_jump_m) + ")");
  }
  if (!(finger_fit_px >= 0 && finger_fit_px <= 1000)) {
    e.push_back("finger_fit_px must be in [0, 1000] (got " + std::to_string(finger_fit_px) + ")");
  }
  if (!(finger_tip_radius_m >= 0 && finger_tip_radius_m <= 0.03)) {
    e.push_back("finger_tip_radius_m must be in [0, 0.03] (got " + std::to_string(finger_tip_radius_m) + ")");
  }
  if (!(finger_base_radius_m >= 0 && finger_base_radius_m <= 0.03)) {
    e.push_back("finger_base_radius_m must be in [0, 0.03] (got " + std::to_string(finger_base_radius_m) + ")");
  }
  if (!(image_constrained_min_deg >= 0 && image_constrained_min_deg <= 90)) {
    e.push_back("image_constrained_min_deg must be in [0, 90] (got " + std::to_string(image_constrained_min_deg) + ")");
  }
  if (!(color_min_contrast >= 0 && color_min_contrast <= 1)) {
    e.push_back("color_min_contrast must be in [0, 1] (got " + std::to_string(color_min_contrast) + ")");
  }
  if (!(color_max_turn_deg > 0 && color_max_turn_deg <= 90)) {
    e.push_back("color_max_turn_deg must be in (0, 90] (got " + std::to_string(color_max_turn_deg) + ")");
  }
  if (!(color_min_resolution_ratio >= 0 && color_min_resolution_ratio <= 100)) {
    e.push_back("color_min_resolution_ratio must be in [0, 100] (got " + std::to_string(color_min_resolution_ratio) +
                ")");
  }
  return e;
}

namespace {

PointingEstimate ByAxis(const std::vector<cv::Point3d>& points, const PointingParams& params, const CameraIntrinsics& k) {
  PointingEstimate e;
  e.method = params.method;
  if (points.size() < 10) return e;
  const PrincipalAxes axes = ComputePrincipalAxes(points);
  const cv::Vec3d v = axes.eigenvectors[0];
  const double s = std::sqrt(axes.eigenvalues[0]);
  if (!(s > 0)) return e;
  const cv::Vec3d c = ToVec(axes.center_m);
  bool tip_positive = true;
  if (params.method == PointingMethod::kExtremityCount) {
    const cv::Vec3d p_plus = c + 2 * s * v, p_minus = c - 2 * s * v;
    const double radius2 = std::pow(params.extremity_radius_weight * s, 2);
    int n_plus = 0, n_minus = 0;
    for (const cv::Point3d& p : points) {
      const cv::Vec3d q = ToVec(p);
      const cv::Vec3d a = q - p_plus, b = q - p_minus;
      if (a.dot(a) <= radius2) ++n_plus;
      if (b.dot(b) <= radius2) ++n_minus;
    }
    tip_positive = n_plus < n_minus || (n_plus == n_minus && n_plus == 0);
  } else {
    double lo = 1e300, hi = -1e300;
    std::vector<double> t(points.size());
    for (size_t i = 0; i < points.size(); ++i) {
      t[i] = (ToVec(points[i]) - c).dot(v);
      lo = std::min(lo, t[i]);
      hi = std::max(hi, t[i]);
    }
    const int bins = params.histogram_bins;
    std::vector<int> hist(static_cast<size_t>(bins), 0);
    const double width = (hi - lo) / bins;
    if (!(width > 0)) return e;
    for (double ti : t) ++hist[static_cast<size_t>(std::clamp(static_cast<int>((ti - lo) / width), 0, bins - 1))];
    // The largest change between adjacent bins; the tip lies on its emptier side.
    int best = 0, best_diff = -1;
    for (int i = 0; i + 1 < bins; ++i) {
      const int diff = std::abs(hist[static_cast<size_t>(i)] - hist[static_cast<size_t>(i + 1)]);
      if (diff > best_diff) {
        best_diff = diff;
        best = i;
      }
    }
    tip_positive = hist[static_cast<size_t>(best + 1)] < hist[static_cast<size_t>(best)];
  }
  e.direction = tip_positive ? v : -v;
  e.origin_m = ToPoint(c + 2 * s * e.direction);
  e.points_used = static_cast<int>(points.size());
  return Finish(e, k);
}

/// The direction of a finger from its 3D points, with the image line fitted in pixels and the depth
/// along it by the Theil-Sen slope (the median of pairwise slopes: robust to a third of outliers,
/// such as mixed pixels). Oriented so that its image is along `towards_tip_px` (the palm-to-tip
/// image direction); nullopt for fewer than 4 points or a degenerate fit.
std::optional<cv::Vec3d> DirectionAlongImageLine(const std::vector<cv::Point3f>& finger, const CameraIntrinsics& k,
                                                 cv::Point2d a, cv::Point2d p0);

std::optional<cv::Vec3d> ImageConstrainedDirection(const std::vector<cv::Point3f>& finger, const CameraIntrinsics& k,
                                                   const cv::Point2d& towards_tip_px) {
  if (finger.size() < 4) return std::nullopt;
  std::vector<cv::Point2f> px;
  px.reserve(finger.size());
  for (const cv::Point3f& p : finger) {
    if (!(p.z > 0)) return std::nullopt;
    px.emplace_back(static_cast<float>(k.fx * p.x / p.z + k.cx), static_cast<float>(k.fy * p.y / p.z + k.cy));
  }
  cv::Vec4f l2;
  cv::fitLine(px, l2, cv::DIST_HUBER, 0, 0.01, 0.01);
  cv::Point2d a(l2[0], l2[1]);
  if (a.dot(towards_tip_px) < 0) a = -a;
  return DirectionAlongImageLine(finger, k, a, cv::Point2d(l2[2], l2[3]));
}

/// The 3D direction of the image line p0 + s a (a unit, towards the tip) with the depth along it
/// from `finger`'s points: the front-most point per pixel step, then the Theil-Sen slope.
std::optional<cv::Vec3d> DirectionAlongImageLine(const std::vector<cv::Point3f>& finger, const CameraIntrinsics& k,
                                                 cv::Point2d a, cv::Point2d p0) {
  if (finger.size() < 3) return std::nullopt;
  std::vector<cv::Point2d> px;
  px.reserve(finger.size());
  for (const cv::Point3f& p : finger) {
    if (!(p.z > 0)) return std::nullopt;
    px.emplace_back(k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy);
  }
  std::vector<double> s(finger.size());
  double s_min = 1e300, s_max = -1e300;
  for (size_t i = 0; i < finger.size(); ++i) {
    s[i] = (px[i] - p0).dot(a);
    s_min = std::min(s_min, s[i]);
    s_max = std::max(s_max, s[i]);
  }
  if (s_max - s_min < 2) return std::nullopt;  // under 2 px long: no image direction
  // Mixed pixels (between the finger and what is behind it) lie behind the finger, never in front:
  // per pixel step along the line only the point nearest the camera stays.
  const int bins = static_cast<int>(std::floor(s_max - s_min)) + 1;
  std::vector<int> front(static_cast<size_t>(bins), -1);
  for (size_t i = 0; i < finger.size(); ++i) {
    const size_t b = static_cast<size_t>(std::clamp(static_cast<int>(std::floor(s[i] - s_min)), 0, bins - 1));
    if (front[b] < 0 || finger[i].z < finger[static_cast<size_t>(front[b])].z) front[b] = static_cast<int>(i);
  }
  std::vector<size_t> kept;
  for (const int i : front) {
    if (i >= 0) kept.push_back(static_cast<size_t>(i));
  }
  if (kept.size() < 3) return std::nullopt;
  std::vector<double> slopes;
  slopes.reserve(kept.size() * (kept.size() - 1) / 2);
  for (size_t a_i = 0; a_i < kept.size(); ++a_i) {
    for (size_t b_i = a_i + 1; b_i < kept.size(); ++b_i) {
      const size_t i = kept[a_i], j = kept[b_i];
      const double ds = s[j] - s[i];
      if (std::abs(ds) >= 0.5) slopes.push_back((finger[j].z - finger[i].z) / ds);
    }
  }
  if (slopes.empty()) return std::nullopt;
  const auto mid = slopes.begin() + static_cast<std::ptrdiff_t>(slopes.size() / 2);
  std::nth_element(slopes.begin(), mid, slopes.end());
  const double g = *mid;
  std::vector<double> z0;
  z0.reserve(kept.size());
  for (const size_t i : kept) z0.push_back(finger[i].z - g * s[i]);
  const auto zmid = z0.begin() + static_cast<std::ptrdiff_t>(z0.size() / 2);
  std::nth_element(z0.begin(), zmid, z0.end());
  auto At = [&](double t) {
    const cv::Point2d q = p0 + a * t;
    return ToVec(BackProject(k, q.x, q.y, *zmid + g * t));
  };
  const cv::Vec3d d = At(s_max) - At(s_min);
  if (!(cv::norm(d) > 0)) return std::nullopt;
  return Unit(d);
}

/// Chromaticity (g, r) / (b + g + r + 1): a surface lit brighter or darker keeps it.
cv::Vec2f Chroma(const cv::Vec3b& v) {
  const float sum = static_cast<float>(v[0]) + static_cast<float>(v[1]) + static_cast<float>(v[2]) + 1.0f;
  return {static_cast<float>(v[1]) / sum, static_cast<float>(v[2]) / sum};
}

/// Per-channel median of chromaticities (reorders `v`).
cv::Vec2f MedianChroma(std::vector<cv::Vec2f>& v) {
  cv::Vec2f m;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  for (int ch = 0; ch < 2; ++ch) {
    std::nth_element(v.begin(), mid, v.end(), [ch](const cv::Vec2f& a, const cv::Vec2f& b) { return a[ch] < b[ch]; });
    m[ch] = (*mid)[ch];
  }
  return m;
}

/// The ray (tip, dir: depth camera, metres) turned into the plane through the colour camera's
/// centre and the finger's line in the colour image; nullopt where colour cannot tell.
///  - The finger's outer `finger_fit_length_m` projected into the colour image: a segment from the
///    base b to the tip t, L pixels long, the finger w pixels wide (kFingerWidthM).
///  - The finger's colour: the median chromaticity at its 3D points' projections; the background's:
///    32 samples 1.75 and 2.25 widths to either side of the outer 70 % (the curled fingers lie
///    beside the base). Background samples of the finger's colour (skin beside it) are dropped;
///    fewer than 5 left, or too little contrast between the two medians: nullopt.
///  - Up to 32 sections across the outer 70 %, 1.5 widths to either side: a sample is finger when
///    its chromaticity is nearer the finger's than any background sample's; the run of finger
///    samples at the section's centre gives the finger's centre there, unless it reaches the end of
///    the section or is wider than 1.6 widths (the finger merged with skin beside it: a face, the
///    other hand). At least 5 centres spanning 0.4 L, or nullopt.
///  - A robust 2D line through the centres; the plane through the camera centre and that line.
std::optional<cv::Vec3d> ColorRefinedDirection(const cv::Vec3d& tip, const cv::Vec3d& dir,
                                               const std::vector<cv::Point3f>& finger, const PointingColor& color,
                                               const PointingParams& params) {
  // An adult index finger's width over its outer phalanges (15 to 18 mm).
  constexpr double kFingerWidthM = 0.016;
  constexpr double kMinLengthPx = 8;  // shorter (a finger seen end-on): the image line is no better in colour
  constexpr double kFrom = 0.3;       // sections and background over the outer 70 %
  constexpr int kMaxSections = 32;
  const CameraIntrinsics& kc = color.intrinsics;
  const cv::Matx33d& rot = color.depth_to_color.rotation;
  const cv::Vec3d& trans = color.depth_to_color.translation_m;
  const cv::Vec3d tip_c = rot * tip + trans, dir_c = rot * dir;
  const cv::Vec3d base_c = tip_c - dir_c * params.finger_fit_length_m;
  if (!(tip_c[2] > 0 && base_c[2] > 0)) return std::nullopt;
  const auto Project = [&](const cv::Vec3d& p) {
    return cv::Point2d(kc.fx * p[0] / p[2] + kc.cx, kc.fy * p[1] / p[2] + kc.cy);
  };
  const cv::Point2d t2 = Project(tip_c), b2 = Project(base_c);
  const double length = cv::norm(t2 - b2);
  if (!(length >= kMinLengthPx)) return std::nullopt;
  const cv::Point2d along = (t2 - b2) * (1.0 / length), across(-along.y, along.x);
  const double width = kFingerWidthM * kc.fx / tip_c[2];
  const cv::Mat& image = color.image;
  const auto ChromaAt = [&](const cv::Point2d& q, cv::Vec2f& out) {
    const int c = static_cast<int>(std::lround(q.x)), r = static_cast<int>(std::lround(q.y));
    if (c < 0 || r < 0 || c >= image.cols || r >= image.rows) return false;
    out = Chroma(image.at<cv::Vec3b>(r, c));
    return true;
  };
  std::vector<cv::Vec2f> fg;
  fg.reserve(finger.size());
  for (const cv::Point3f& p : finger) {
    cv::Vec2f x;
    if (ChromaAt(Project(rot * cv::Vec3d(p.x, p.y, p.z) + trans), x)) fg.push_back(x);
  }
  constexpr int kBackgroundAlong = 8;
  std::vector<cv::Vec2f> bg;
  bg.reserve(4 * kBackgroundAlong);
  for (int i = 0; i < kBackgroundAlong; ++i) {
    const double a = length * (kFrom + (1 - kFrom) * (i + 0.5) / kBackgroundAlong);
    for (const double side : {-2.25, -1.75, 1.75, 2.25}) {
      cv::Vec2f x;
      if (ChromaAt(b2 + along * a + across * (side * width), x)) bg.push_back(x);
    }
  }
  if (fg.size() < 3) return std::nullopt;
  const cv::Vec2f finger_chroma = MedianChroma(fg);
  // Samples of the finger's own colour are skin beside it (a curled finger, the face), not
  // background: as references they would leave only the pixels nearest the median as finger.
  std::erase_if(bg, [&](const cv::Vec2f& b) { return cv::norm(b - finger_chroma) < params.color_min_contrast; });
  if (bg.size() < 5) return std::nullopt;
  std::vector<cv::Vec2f> bg_sorted = bg;
  if (cv::norm(finger_chroma - MedianChroma(bg_sorted)) < params.color_min_contrast) return std::nullopt;
  const auto IsFinger = [&](const cv::Vec2f& x) {
    const cv::Vec2f df = x - finger_chroma;
    const float to_finger = df.dot(df);
    for (const cv::Vec2f& b : bg) {
      const cv::Vec2f db = x - b;
      if (db.dot(db) <= to_finger) return false;
    }
    return true;
  };
  const double half = 1.5 * width, max_run = 1.6 * width;
  const double step = std::max(1.0, width / 16);  // across a section, pixels
  const int samples = static_cast<int>(2 * half / step) + 1;
  const int centre = samples / 2;
  const double a_from = kFrom * length, a_to = length - 0.3 * width;
  const double a_step = std::max(1.0, (a_to - a_from) / kMaxSections);
  std::vector<uint8_t> is_finger(static_cast<size_t>(samples));
  std::vector<cv::Point2f> centres;
  centres.reserve(kMaxSections + 1);
  for (double a = a_from; a <= a_to; a += a_step) {
    const cv::Point2d mid = b2 + along * a;
    for (int j = 0; j < samples; ++j) {
      cv::Vec2f x;
      is_finger[static_cast<size_t>(j)] = ChromaAt(mid + across * (j * step - half), x) && IsFinger(x);
    }
    // The run at the centre, or starting within two samples of it.
    int seed = -1;
    for (int dj = 0; dj <= 2 && seed < 0; ++dj) {
      if (is_finger[static_cast<size_t>(centre + dj)]) {
        seed = centre + dj;
      } else if (is_finger[static_cast<size_t>(centre - dj)]) {
        seed = centre - dj;
      }
    }
    if (seed < 0) continue;
    int lo = seed, hi = seed;
    while (lo > 0 && is_finger[static_cast<size_t>(lo - 1)]) --lo;
    while (hi + 1 < samples && is_finger[static_cast<size_t>(hi + 1)]) ++hi;
    if (lo == 0 || hi == samples - 1 || (hi - lo + 1) * step > max_run) continue;
    const cv::Point2d q = mid + across * (0.5 * (lo + hi) * step - half);
    centres.emplace_back(static_cast<float>(q.x), static_cast<float>(q.y));
  }
  if (centres.size() < 5) return std::nullopt;
  double s_min = 1e300, s_max = -1e300;
  for (const cv::Point2f& q : centres) {
    const double s = (cv::Point2d(q) - b2).dot(along);
    s_min = std::min(s_min, s);
    s_max = std::max(s_max, s);
  }
  if (s_max - s_min < 0.4 * length) return std::nullopt;
  cv::Vec4f l2;
  cv::fitLine(centres, l2, cv::DIST_HUBER, 0, 0.01, 0.01);
  const cv::Vec3d r1((l2[2] - kc.cx) / kc.fx, (l2[3] - kc.cy) / kc.fy, 1.0);
  const cv::Vec3d r2((l2[2] + l2[0] - kc.cx) / kc.fx, (l2[3] + l2[1] - kc.cy) / kc.fy, 1.0);
  const cv::Vec3d normal = r1.cross(r2);
  if (!(cv::norm(normal) > 0)) return std::nullopt;
  const cv::Vec3d n = Unit(normal);
  const cv::Vec3d in_plane = dir_c - n * n.dot(dir_c);
  if (!(cv::norm(in_plane) > 0.1)) return std::nullopt;
  const cv::Vec3d refined = Unit(rot.t() * in_plane);
  if (AngleBetweenDeg(refined, dir) > params.color_max_turn_deg) return std::nullopt;
  return refined;
}

PointingEstimate ByFingerLine(const HandObservation& hand, const cv::Mat& depth, double unit, const CameraIntrinsics& k,
                              const PointingParams& params, const PointingColor& color) {
  PointingEstimate e;
  e.method = PointingMethod::kFingerLine;
  if (hand.contour.empty() || !(hand.palm_radius_px > 0)) return e;
  const auto RefineByColor = [&](PointingEstimate& est, const std::vector<cv::Point3f>& points) {
    if (!params.color_refine || color.image.empty()) return;
    if (color.intrinsics.fx < params.color_min_resolution_ratio * k.fx) return;
    if (const auto d = ColorRefinedDirection(ToVec(est.origin_m), est.direction, points, color, params)) {
      est.direction = *d;
      est.color_refined = true;
    }
  };
  // Distances from the inscribed circle's centre (the reported palm centre is shifted towards the
  // wrist, which would make any hand look as if a finger stuck out).
  const cv::Point2d palm = hand.palm_center_dt_px;
  // The pointing fingertip: the recognised one farthest from the palm, else the contour point of
  // the walk around the fingers farthest from the palm centre.
  cv::Point2d tip;
  double best = -1;
  if (!hand.fingertips.empty()) {
    for (const Fingertip& f : hand.fingertips) {
      const double d = cv::norm(f.px - palm);
      if (d > best) {
        best = d;
        tip = f.px;
      }
    }
  } else {
    const int end = hand.wrist_b_index > 0 ? hand.wrist_b_index : static_cast<int>(hand.contour.size()) - 1;
    for (int i = 0; i <= end; ++i) {
      const double d = cv::norm(cv::Point2d(hand.contour[static_cast<size_t>(i)]) - palm);
      if (d > best) {
        best = d;
        tip = hand.contour[static_cast<size_t>(i)];
      }
    }
  }
  const double r = hand.palm_radius_px;
  if (best < params.finger_exclusion_palm_radii * r) return e;  // no finger sticks out
  const cv::Point tip_pixel(static_cast<int>(std::lround(tip.x)), static_cast<int>(std::lround(tip.y)));
  // The fingertip's depth; sensors often lose the very tip, so walk in towards the palm until the
  // hand has depth (at most a palm radius).
  // The window reaches half a palm radius in from the tip (finger pixels, past the mixed pixels of
  // the very edge).
  const int window = std::max(2, static_cast<int>(std::lround(0.3 * r)));
  HandReach reach;
  if (hand.metric && hand.palm_center_m.z > 0) reach = {true, ToVec(hand.palm_center_m), params.hand_reach_m};
  const auto [lo, hi] = reach.DepthUnits(unit);
  const auto Px = [](const cv::Point2d& q) {
    return cv::Point(static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y)));
  };
  const cv::Point2d inward = tip + (palm - tip) * (0.5 * window / best);
  double tip_units = MedianHandDepth(depth, hand, Px(inward), window, lo, hi);
  for (double back = window; tip_units <= 0 && back <= r; back += 1) {
    tip_units = MedianHandDepth(depth, hand, Px(tip + (palm - tip) * (back / best)), window, lo, hi);
  }
  if (tip_units <= 0) return e;
  const double tip_z = tip_units * unit;
  const cv::Point3d tip_3d = BackProject(k, tip.x, tip.y, tip_z);
  const cv::Point2d axis2 = (tip - palm) * (1.0 / best);
  const double halfwidth = params.finger_halfwidth_palm_radii * r;
  const double exclusion = params.finger_exclusion_palm_radii * r;
  const double length2 = params.finger_length_m * params.finger_length_m;

  // Every hand point with depth, back-projected once; the image pixel stays beside it for the first,
  // image-space selection.
  struct HandPoint {
    cv::Point2d px;
    cv::Vec3d m;
  };
  std::vector<HandPoint> hand_points;
  hand_points.reserve(static_cast<size_t>(hand.area_px));
  const cv::Rect box = hand.bbox_px & cv::Rect(0, 0, depth.cols, depth.rows);
  for (int row = box.y; row < box.br().y; ++row) {
    const uint16_t* d = depth.ptr<uint16_t>(row);
    const uint8_t* m = hand.mask.ptr<uint8_t>(row - hand.bbox_px.y);
    for (int col = box.x; col < box.br().x; ++col) {
      if (m[col - hand.bbox_px.x] && d[col]) {
        const cv::Vec3d p = ToVec(BackProject(k, col, row, d[col] * unit));
        if (reach.Contains(p)) hand_points.push_back({cv::Point2d(col, row), p});
      }
    }
  }
  // First selection: beyond the palm, near the tip-to-palm line in the image, near the tip in 3D.
  std::vector<cv::Point3f> finger;
  const cv::Vec3d tip_v = ToVec(tip_3d);
  for (const HandPoint& hp : hand_points) {
    const cv::Point2d q = hp.px - palm;
    const double along = q.dot(axis2);
    if (along < exclusion) continue;
    const double across = std::abs(q.x * axis2.y - q.y * axis2.x);
    if (across > halfwidth) continue;
    if (hp.m[2] - tip_z > params.max_tip_depth_jump_m + params.finger_length_m) continue;
    const cv::Vec3d dp = hp.m - tip_v;
    if (dp.dot(dp) > length2) continue;
    finger.emplace_back(static_cast<float>(hp.m[0]), static_cast<float>(hp.m[1]), static_cast<float>(hp.m[2]));
  }
  // The finger's image line from its mask pixels (with depth or without: on a far finger most have
  // none), as a direction towards the tip and a point on it; palm centre to tip for fewer than 3.
  const auto MaskLine = [&]() -> std::pair<cv::Point2d, cv::Point2d> {
    std::vector<cv::Point2f> finger_px;
    for (int row = box.y; row < box.br().y; ++row) {
      const uint8_t* m = hand.mask.ptr<uint8_t>(row - hand.bbox_px.y);
      for (int col = box.x; col < box.br().x; ++col) {
        if (!m[col - hand.bbox_px.x]) continue;
        const cv::Point2d q = cv::Point2d(col, row) - palm;
        if (q.dot(axis2) >= exclusion && std::abs(q.x * axis2.y - q.y * axis2.x) <= halfwidth) {
          finger_px.emplace_back(static_cast<float>(col), static_cast<float>(row));
        }
      }
    }
    if (finger_px.size() < 3) return {axis2, palm};
    cv::Vec4f l2;
    cv::fitLine(finger_px, l2, cv::DIST_HUBER, 0, 0.01, 0.01);
    cv::Point2d a(l2[0], l2[1]);
    if (a.dot(axis2) < 0) a = -a;
    return {a, cv::Point2d(l2[2], l2[3])};
  };
  // A finger's pixel count falls with the square of its distance: the minimum is for 1 m and less.
  const int min_points =
      std::max(4, static_cast<int>(std::lround(params.min_finger_points / std::max(1.0, tip_z * tip_z))));
  if (static_cast<int>(finger.size()) < min_points) {
    // Too few finger pixels with depth (a far hand: a finger is two pixels wide at 2.5 m and the
    // sensor loses most of them): the ray runs from the tip along the hand's image axis towards it,
    // with the depth slope of the hand's points near that axis.
    std::vector<cv::Point3f> near_axis;
    for (const HandPoint& hp : hand_points) {
      const cv::Point2d q = hp.px - palm;
      if (q.dot(axis2) < 0 || std::abs(q.x * axis2.y - q.y * axis2.x) > r) continue;
      if (hp.m[2] - tip_z > params.max_tip_depth_jump_m + params.finger_length_m) continue;
      near_axis.emplace_back(static_cast<float>(hp.m[0]), static_cast<float>(hp.m[1]), static_cast<float>(hp.m[2]));
    }
    if (static_cast<int>(near_axis.size()) < 2 * min_points) return e;
    const auto [a, p0] = MaskLine();
    const auto d = DirectionAlongImageLine(near_axis, k, a, p0);
    if (!d) return e;
    e.direction = *d;
    e.origin_m = tip_3d;
    e.points_used = static_cast<int>(near_axis.size());
    RefineByColor(e, near_axis);
    return Finish(e, k);
  }
  // The first fits use at most kMaxFitPoints evenly spread points, the last ones kMaxLinePoints.
  constexpr size_t kMaxFitPoints = 200;
  cv::Vec6f line = FitLineSpread(finger, kMaxFitPoints, cv::DIST_HUBER);
  cv::Vec3d dir = Unit(cv::Vec3d(line[0], line[1], line[2]));
  cv::Vec3d on_line(line[3], line[4], line[5]);
  // Towards the tip: the palm centre lies behind.
  const cv::Vec3d palm_3d = hand.metric ? ToVec(hand.palm_center_m)
                                        : ToVec(BackProject(k, palm.x, palm.y, tip_z));
  if (dir.dot(ToVec(tip_3d) - palm_3d) < 0) dir = -dir;
  // The first selection is cut by image-space bounds, slanted to the finger in 3D, which tilts the
  // fit. Select again around the fitted line, cut perpendicular to it, and fit again (twice: the
  // second pass starts from a line already along the finger).
  const double radius2 = params.finger_radius_m * params.finger_radius_m;
  // The refit's length: `finger_fit_length_m`, shortened on near hands to what `finger_fit_px`
  // pixels cover (at least 3.5 cm, two phalanges): there a finger has pixels to spare, and the
  // knuckles and the curled fingers beside the finger's base tilt a longer fit towards the camera.
  const double fit_length_m =
      params.finger_fit_px > 0
          ? std::clamp(params.finger_fit_px * tip_z / k.fx, std::min(0.035, params.finger_fit_length_m), params.finger_fit_length_m)
          : params.finger_fit_length_m;
  // The farthest hand point along the line among those near it.
  auto TipAlong = [&](const cv::Vec3d& from, const cv::Vec3d& along) {
    double t_tip = -1e300;
    for (const HandPoint& hp : hand_points) {
      const double t = (hp.m - from).dot(along);
      const cv::Vec3d off = hp.m - from - t * along;
      if (off.dot(off) <= radius2) t_tip = std::max(t_tip, t);
    }
    return t_tip;
  };
  bool refitted = false;  // `finger` is a refit's selection around the line (no gross outliers)
  for (int pass = 0; pass < 2; ++pass) {
    const double t_tip = TipAlong(on_line, dir);
    std::vector<cv::Point3f> again;
    const double t_from = t_tip - fit_length_m;
    for (const HandPoint& hp : hand_points) {
      const cv::Vec3d& p = hp.m;
      const double t = (p - on_line).dot(dir);
      const cv::Vec3d off = p - on_line - t * dir;
      if (t >= t_from && off.dot(off) <= radius2) {
        again.emplace_back(static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]));
      }
    }
    if (static_cast<int>(again.size()) >= min_points) {
      // Least squares: the selection around the line has no gross outliers left, and cv::fitLine's
      // robust fits cost many iterations each (the passes took half of the time with Huber).
      line = FitLineSpread(again, kMaxFitPoints, cv::DIST_L2);
      const cv::Vec3d refined = Unit(cv::Vec3d(line[0], line[1], line[2]));
      const cv::Vec3d previous = dir;
      dir = refined.dot(dir) < 0 ? -refined : refined;
      on_line = cv::Vec3d(line[3], line[4], line[5]);
      finger.swap(again);
      refitted = true;
      // A pass that turned the line by under a degree selected what the next would select.
      if (AngleBetweenDeg(previous, dir) < 1.0) break;
    }
  }
  // The origin: the farthest finger point along the line, projected on it.
  double t_max = -1e300;
  for (const cv::Point3f& p : finger) t_max = std::max(t_max, (cv::Vec3d(p.x, p.y, p.z) - on_line).dot(dir));
  e.origin_m = ToPoint(on_line + t_max * dir);
  // The camera sees the finger's near side, the surface one radius in front of the axis, and a
  // finger narrows towards its tip: the surface line is tilted away from the camera against the
  // axis. Each point goes back along its viewing ray by the local radius (tapering linearly from
  // finger_base_radius_m at the fit's inner end to finger_tip_radius_m at the tip) and the line is
  // fitted again.
  // (At most kMaxLinePoints evenly spread points take part in the last fits: a near finger has
  // hundreds, and a line needs far fewer.)
  constexpr size_t kMaxLinePoints = 120;
  SpreadInPlace(finger, kMaxLinePoints);
  if (params.finger_tip_radius_m > 0 && static_cast<int>(finger.size()) >= min_points) {
    double t_min = 1e300;
    for (const cv::Point3f& p : finger) t_min = std::min(t_min, (cv::Vec3d(p.x, p.y, p.z) - on_line).dot(dir));
    const double span = std::max(t_max - t_min, 1e-6);
    for (cv::Point3f& p : finger) {
      const cv::Vec3d q(p.x, p.y, p.z);
      const double u = std::clamp((t_max - (q - on_line).dot(dir)) / span, 0.0, 1.0);
      const double radius = params.finger_tip_radius_m + u * (params.finger_base_radius_m - params.finger_tip_radius_m);
      const cv::Vec3d back = q + radius * Unit(q);
      p = cv::Point3f(static_cast<float>(back[0]), static_cast<float>(back[1]), static_cast<float>(back[2]));
    }
    // Least squares on a refit's selection (as the refits), Huber on the first fit's.
    cv::fitLine(finger, line, refitted ? cv::DIST_L2 : cv::DIST_HUBER, 0, 0.01, 0.01);
    const cv::Vec3d refined = Unit(cv::Vec3d(line[0], line[1], line[2]));
    dir = refined.dot(dir) < 0 ? -refined : refined;
  }
  // Depth is the noisy coordinate (and mixed pixels between a finger and the body behind it lie along
  // the viewing ray), the image position is not: the direction is taken again from the finger's
  // line in the image and a robust (Theil-Sen) depth slope along it.
  // The two agree within a few degrees on clean depth, where the 3D fit is the better of them; a
  // larger disagreement is the 3D fit pulled by outliers.
  if (params.image_constrained) {
    const auto d2 = ImageConstrainedDirection(finger, k, axis2);
    if (d2 && AngleBetweenDeg(*d2, dir) > params.image_constrained_min_deg) dir = *d2;
  }
  e.direction = dir;
  e.points_used = static_cast<int>(finger.size());
  RefineByColor(e, finger);
  return Finish(e, k);
}

}  // namespace

PointingColor PointingColorOf(const RgbdFrame& frame) {
  const CameraIntrinsics& kc = frame.calibration.color;
  if (!frame.has_color() || frame.color.type() != CV_8UC3 || frame.color.cols != kc.width ||
      frame.color.rows != kc.height) {
    return {};
  }
  return {frame.color, kc, frame.calibration.depth_to_color};
}

PointingEstimate EstimatePointing(const HandObservation& hand, const cv::Mat& depth, double depth_unit_m,
                                  const CameraIntrinsics& k, const PointingParams& params, const PointingColor& color) {
  ThrowIfInvalid(params.Validate(), "EstimatePointing: invalid PointingParams");
  internal::RequireType(depth, CV_16UC1, "EstimatePointing", "depth");
  if (!color.image.empty()) {
    internal::RequireType(color.image, CV_8UC3, "EstimatePointing", "color.image");
    if (color.image.cols != color.intrinsics.width || color.image.rows != color.intrinsics.height) {
      throw InvalidArgument("EstimatePointing: color.image is " + internal::SizeString(color.image.size()) +
                            " but color.intrinsics are for " +
                            internal::SizeString({color.intrinsics.width, color.intrinsics.height}));
    }
    ThrowIfInvalid(color.intrinsics.Validate(), "EstimatePointing: invalid color.intrinsics");
    ThrowIfInvalid(color.depth_to_color.Validate(), "EstimatePointing: invalid color.depth_to_color");
  }
  PointingEstimate none;
  none.method = params.method;
  if (!(depth_unit_m > 0) || hand.mask.empty()) return none;
  RequireMetricDepth(depth, depth_unit_m, k, "EstimatePointing");
  if (params.method == PointingMethod::kFingerLine) return ByFingerLine(hand, depth, depth_unit_m, k, params, color);
  return ByAxis(HandPoints(hand, {depth, depth_unit_m, k}, {.max_points = params.max_points}), params, k);
}

std::vector<std::string> PlaneFitParams::Validate() const {
  std::vector<std::string> e;
  if (!(inlier_m > 0 && inlier_m <= 1)) e.push_back("inlier_m must be in (0, 1] (got " + std::to_string(inlier_m) + ")");
  if (iterations < 1 || iterations > 100000) {
    e.push_back("iterations must be in 1..100000 (got " + std::to_string(iterations) + ")");
  }
  if (sample_step_px < 1 || sample_step_px > 64) {
    e.push_back("sample_step_px must be in 1..64 (got " + std::to_string(sample_step_px) + ")");
  }
  return e;
}

std::optional<Plane> FitDominantPlane(const cv::Mat& depth, double depth_unit_m, const CameraIntrinsics& k,
                                      const PlaneFitParams& params, const cv::Mat& exclude) {
  ThrowIfInvalid(params.Validate(), "FitDominantPlane: invalid PlaneFitParams");
  RequireMetricDepth(depth, depth_unit_m, k, "FitDominantPlane");
  if (!exclude.empty()) {
    internal::RequireType(exclude, CV_8UC1, "FitDominantPlane", "exclude");
    internal::RequireSize(exclude, depth.size(), "FitDominantPlane", "exclude", "depth");
  }
  // The sampled points as three arrays (structure of arrays): the RANSAC scoring and the inlier
  // passes below are then plain loops over memory in order, which the kernels vectorise.
  std::vector<double> px, py, pz;
  const size_t cap = static_cast<size_t>((depth.rows / params.sample_step_px + 1) * (depth.cols / params.sample_step_px + 1));
  px.reserve(cap);
  py.reserve(cap);
  pz.reserve(cap);
  for (int r = 0; r < depth.rows; r += params.sample_step_px) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const uint8_t* x = exclude.empty() ? nullptr : exclude.ptr<uint8_t>(r);
    for (int c = 0; c < depth.cols; c += params.sample_step_px) {
      if (!d[c] || (x && x[c])) continue;
      const cv::Point3d q = BackProject(k, c, r, d[c] * depth_unit_m);
      px.push_back(q.x);
      py.push_back(q.y);
      pz.push_back(q.z);
    }
  }
  if (px.size() < 3) return std::nullopt;
  const auto point = [&](size_t i) { return cv::Vec3d(px[i], py[i], pz[i]); };
  cv::RNG rng(params.seed);
  const int n = static_cast<int>(px.size());
  // Hypotheses are scored on an evenly spread subset (at most kScoreSample points: the inlier
  // fraction is estimated to about +-2 %, plenty to rank planes), the winner on all points.
  constexpr int kScoreSample = 1024;
  const int stride = std::max(1, n / kScoreSample);
  std::vector<double> sx, sy, sz;
  sx.reserve(static_cast<size_t>(n / stride + 1));
  sy.reserve(sx.capacity());
  sz.reserve(sx.capacity());
  for (int i = 0; i < n; i += stride) {
    sx.push_back(px[static_cast<size_t>(i)]);
    sy.push_back(py[static_cast<size_t>(i)]);
    sz.push_back(pz[static_cast<size_t>(i)]);
  }
  const size_t ns = sx.size();
  const double* X = sx.data();
  const double* Y = sy.data();
  const double* Z = sz.data();
  Plane best;
  best.inliers = -1;
  for (int it = 0; it < params.iterations; ++it) {
    const cv::Vec3d a = point(static_cast<size_t>(rng.uniform(0, n)));
    const cv::Vec3d b = point(static_cast<size_t>(rng.uniform(0, n)));
    const cv::Vec3d c = point(static_cast<size_t>(rng.uniform(0, n)));
    const cv::Vec3d normal = (b - a).cross(c - a);
    const double len = cv::norm(normal);
    if (len < 1e-9) continue;
    const cv::Vec3d nn = normal / len;
    const double d = nn.dot(a);
    int inliers = 0;
    const double n0 = nn[0], n1 = nn[1], n2 = nn[2], tol = params.inlier_m;
    // Counted in chunks; a hypothesis that can no longer beat the best stops (it only wins with
    // more inliers, so the plane chosen is the same as with full counts).
    constexpr size_t kChunk = 256;
    for (size_t i0 = 0; i0 < ns; i0 += kChunk) {
      if (inliers + static_cast<int>(ns - i0) <= best.inliers) break;
      const size_t chunk = std::min(ns, i0 + kChunk) - i0;
      inliers += internal::CountNearPlaneD(X + i0, Y + i0, Z + i0, chunk, n0, n1, n2, d, tol);
    }
    if (inliers > best.inliers) best = {nn, d, inliers};
  }
  if (best.inliers < 0) return std::nullopt;
  // Least-squares refinement on all inliers: the normal is the eigenvector of the smallest
  // eigenvalue of their covariance. (n0 x + n1 y + n2 z is the same sum as normal.dot(p).)
  std::vector<uint8_t> inlier(px.size());
  const int count = internal::MarkNearPlaneD(px.data(), py.data(), pz.data(), px.size(), best.normal[0], best.normal[1],
                                             best.normal[2], best.d, params.inlier_m, inlier.data());
  if (count < std::max(3, n / 10)) return std::nullopt;
  cv::Vec3d mean(0, 0, 0);
  for (size_t i = 0; i < px.size(); ++i)
    if (inlier[i]) mean += point(i);
  mean /= static_cast<double>(count);
  cv::Matx33d cov = cv::Matx33d::zeros();
  for (size_t i = 0; i < px.size(); ++i) {
    if (!inlier[i]) continue;
    const cv::Vec3d q = point(i) - mean;
    cov += q * q.t();
  }
  cv::Mat eigenvalues, eigenvectors;
  cv::eigen(cv::Mat(cov), eigenvalues, eigenvectors);  // descending eigenvalues
  cv::Vec3d normal(eigenvectors.at<double>(2, 0), eigenvectors.at<double>(2, 1), eigenvectors.at<double>(2, 2));
  normal = Unit(normal);
  if (normal.dot(best.normal) < 0) normal = -normal;
  Plane out{normal, normal.dot(mean), 0};
  out.inliers = internal::CountNearPlaneD(px.data(), py.data(), pz.data(), px.size(), out.normal[0], out.normal[1],
                                          out.normal[2], out.d, params.inlier_m);
  return out;
}

std::optional<cv::Point3d> IntersectRayPlane(const cv::Point3d& origin_m, const cv::Vec3d& direction,
                                             const Plane& plane) {
  const cv::Vec3d dir = Unit(direction);
  const double cosine = plane.normal.dot(dir);
  if (std::abs(cosine) < 1e-6) return std::nullopt;
  const double t = (plane.d - plane.normal.dot(ToVec(origin_m))) / cosine;
  if (t <= 0) return std::nullopt;
  return ToPoint(ToVec(origin_m) + t * dir);
}

std::vector<std::string> RayMarchParams::Validate() const {
  std::vector<std::string> e;
  if (!(start_m >= 0)) e.push_back("start_m must be >= 0 (got " + std::to_string(start_m) + ")");
  if (!(max_m > start_m)) e.push_back("max_m must be > start_m (got " + std::to_string(max_m) + ")");
  if (!(step_m > 0 && step_m <= 0.5)) e.push_back("step_m must be in (0, 0.5] (got " + std::to_string(step_m) + ")");
  if (!(tolerance_m > 0)) e.push_back("tolerance_m must be > 0 (got " + std::to_string(tolerance_m) + ")");
  return e;
}

std::optional<SurfaceHit> MarchRay(const cv::Point3d& origin_m, const cv::Vec3d& direction, const cv::Mat& depth,
                                   double depth_unit_m, const CameraIntrinsics& k, const RayMarchParams& params,
                                   const cv::Mat& regions, const cv::Mat& ignore) {
  ThrowIfInvalid(params.Validate(), "MarchRay: invalid RayMarchParams");
  RequireMetricDepth(depth, depth_unit_m, k, "MarchRay");
  if (!regions.empty()) {
    internal::RequireType(regions, CV_32SC1, "MarchRay", "regions");
    internal::RequireSize(regions, depth.size(), "MarchRay", "regions", "depth");
  }
  if (!ignore.empty()) {
    internal::RequireType(ignore, CV_8UC1, "MarchRay", "ignore");
    internal::RequireSize(ignore, depth.size(), "MarchRay", "ignore", "depth");
  }
  const cv::Vec3d dir = Unit(direction);
  const cv::Vec3d o = ToVec(origin_m);
  // Signed gap between the ray point at t and the observed surface (> 0: in front of it); nullopt
  // outside the image, on an ignored pixel, or with no depth.
  const auto gap = [&](double t, cv::Point* pixel) -> std::optional<double> {
    const cv::Vec3d p = o + t * dir;
    if (p[2] <= 0) return std::nullopt;
    const cv::Point2d px = Project(k, ToPoint(p));
    const cv::Point q(static_cast<int>(std::lround(px.x)), static_cast<int>(std::lround(px.y)));
    if (q.x < 0 || q.y < 0 || q.x >= depth.cols || q.y >= depth.rows) return std::nullopt;
    if (!ignore.empty() && ignore.at<uint8_t>(q)) return std::nullopt;
    const uint16_t d = depth.at<uint16_t>(q);
    if (!d) return std::nullopt;
    if (pixel) *pixel = q;
    return d * depth_unit_m - p[2];
  };
  double t_prev = params.start_m;
  for (double t = params.start_m; t <= params.max_m; t += params.step_m) {
    const cv::Vec3d p = o + t * dir;
    if (p[2] <= 0) break;
    const cv::Point2d px = Project(k, ToPoint(p));
    if (px.x < -0.5 || px.y < -0.5 || px.x > depth.cols - 0.5 || px.y > depth.rows - 0.5) break;  // left the view
    cv::Point pixel;
    const std::optional<double> g = gap(t, &pixel);
    if (g && *g <= 0) {
      if (-*g > params.tolerance_m) {  // passed behind an occluding edge
        t_prev = t;
        continue;
      }
      // Bisection between the last point in front and this one.
      double lo = t_prev, hi = t;
      for (int i = 0; i < 20; ++i) {
        const double mid = 0.5 * (lo + hi);
        cv::Point mp;
        const std::optional<double> gm = gap(mid, &mp);
        if (gm && *gm <= 0) {
          hi = mid;
          pixel = mp;
        } else {
          lo = mid;
        }
      }
      SurfaceHit hit;
      hit.distance_m = hi;
      hit.point_m = ToPoint(o + hi * dir);
      hit.pixel = pixel;
      hit.region_id = regions.empty() ? 0 : regions.at<int>(pixel);
      return hit;
    }
    t_prev = t;
  }
  return std::nullopt;
}

cv::Mat LabelDepthRegions(const cv::Mat& depth, double depth_unit_m, double max_step_m) {
  internal::RequireType(depth, CV_16UC1, "LabelDepthRegions", "depth");
  if (!(depth_unit_m > 0) || !(max_step_m > 0)) {
    throw InvalidArgument("LabelDepthRegions: depth_unit_m and max_step_m must be > 0");
  }
  const double step = max_step_m / depth_unit_m;
  // Interior pixels: valid, and no 4-neighbour across a depth jump. Components of those, then each
  // jump pixel joins a neighbouring region of its own depth.
  cv::Mat interior(depth.size(), CV_8UC1, cv::Scalar(0));
  for (int r = 0; r < depth.rows; ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const uint16_t* up = r > 0 ? depth.ptr<uint16_t>(r - 1) : nullptr;
    const uint16_t* down = r + 1 < depth.rows ? depth.ptr<uint16_t>(r + 1) : nullptr;
    uint8_t* out = interior.ptr<uint8_t>(r);
    for (int c = 0; c < depth.cols; ++c) {
      if (!d[c]) continue;
      const auto near = [&](uint16_t n) { return !n || std::abs(double(n) - d[c]) < step; };
      bool ok = (c == 0 || near(d[c - 1])) && (c + 1 == depth.cols || near(d[c + 1])) && (!up || near(up[c])) &&
                (!down || near(down[c]));
      out[c] = ok ? 255 : 0;
    }
  }
  cv::Mat labels;
  cv::connectedComponents(interior, labels, 4, CV_32S);
  for (int r = 0; r < depth.rows; ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    int* l = labels.ptr<int>(r);
    for (int c = 0; c < depth.cols; ++c) {
      if (!d[c] || l[c]) continue;
      double best = step;
      const int dr[4] = {-1, 1, 0, 0}, dc[4] = {0, 0, -1, 1};
      for (int i = 0; i < 4; ++i) {
        const int rr = r + dr[i], cc = c + dc[i];
        if (rr < 0 || cc < 0 || rr >= depth.rows || cc >= depth.cols) continue;
        const int nl = labels.at<int>(rr, cc);
        const uint16_t nd = depth.at<uint16_t>(rr, cc);
        if (nl && nd && std::abs(double(nd) - d[c]) < best) {
          best = std::abs(double(nd) - d[c]);
          l[c] = nl;
        }
      }
    }
  }
  return labels;
}

std::string ToString(HandState state) {
  switch (state) {
    case HandState::kOpen: return "open";
    case HandState::kClosed: return "closed";
    case HandState::kLasso: return "lasso";
    case HandState::kUnknown: break;
  }
  return "unknown";
}

HandState HandStateFromFingers(int finger_count, bool index_extended) {
  if (finger_count < 0) return HandState::kUnknown;
  if (finger_count == 0) return HandState::kClosed;
  if (index_extended && finger_count <= 2) return HandState::kLasso;
  if (finger_count >= 3) return HandState::kOpen;
  return HandState::kUnknown;
}

std::vector<std::string> HandStateFilterParams::Validate() const {
  std::vector<std::string> e;
  if (frames_to_switch < 1 || frames_to_switch > 100) {
    e.push_back("frames_to_switch must be in 1..100 (got " + std::to_string(frames_to_switch) + ")");
  }
  return e;
}

HandStateFilter::HandStateFilter(const HandStateFilterParams& params) : params_(params) {
  ThrowIfInvalid(params.Validate(), "HandStateFilter: invalid HandStateFilterParams");
}

HandState HandStateFilter::Update(HandState observed) {
  if (observed == HandState::kUnknown) return state_;
  if (observed == state_) {
    run_ = 0;
    candidate_ = HandState::kUnknown;
    return state_;
  }
  if (observed == candidate_) {
    ++run_;
  } else {
    candidate_ = observed;
    run_ = 1;
  }
  if (state_ == HandState::kUnknown || run_ >= params_.frames_to_switch) {
    state_ = observed;
    run_ = 0;
    candidate_ = HandState::kUnknown;
  }
  return state_;
}

double AngleBetweenDeg(const cv::Vec3d& a, const cv::Vec3d& b) {
  const double na = cv::norm(a), nb = cv::norm(b);
  if (na == 0 || nb == 0) return 180;
  return std::acos(std::clamp(a.dot(b) / (na * nb), -1.0, 1.0)) * 180.0 / CV_PI;
}

}  // namespace rgbdhand
