// The centre-distance curve, finger segments (threshold decomposition, Lasso) and fingertips (issue 6).

#include <algorithm>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/error.h"
#include "rgbdhand/hand_features.h"

namespace rgbdhand {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
constexpr double kMinNotchPx = 1.5;  // the touching-finger pass: a notch must be this deep in pixels

double Wrap360(double a) {
  a = std::fmod(a, 360.0);
  return a < 0 ? a + 360.0 : a;
}

// Image angle (0 = +x, 90 = up) of a direction given in image coordinates.
double ImageAngle(cv::Point2d v) { return std::atan2(-v.y, v.x) / kDeg; }


}  // namespace

std::vector<std::string> CurveParams::Validate() const {
  std::vector<std::string> p;
  if (!(step_deg >= 0.25 && step_deg <= 10)) p.push_back("step_deg must be in [0.25, 10] (got " + std::to_string(step_deg) + ")");
  return p;
}

std::vector<std::string> FingerParams::Validate() const {
  std::vector<std::string> p;
  if (!(threshold >= 1 && threshold <= 4)) p.push_back("threshold must be in [1, 4]");
  if (!(rope_length >= 0.1 && rope_length <= 3)) p.push_back("rope_length must be in [0.1, 3]");
  if (!(min_tip >= 0 && min_tip <= 5)) p.push_back("min_tip must be in [0, 5]");
  if (!(min_height >= 0 && min_height <= 5)) p.push_back("min_height must be in [0, 5]");
  if (!(min_mean_width >= 0 && min_mean_width <= 1)) p.push_back("min_mean_width must be in [0, 1]");
  if (!(wrist_margin_deg >= 0 && wrist_margin_deg <= 90)) p.push_back("wrist_margin_deg must be in [0, 90]");
  if (max_fingers < 1 || max_fingers > 10) p.push_back("max_fingers must be in [1, 10]");
  if (!(rise_eps >= 0 && rise_eps <= 0.5)) p.push_back("rise_eps must be in [0, 0.5]");
  if (!(tip_band >= 0 && tip_band <= 1)) p.push_back("tip_band must be in [0, 1]");
  if (!(finger_width >= 0.1 && finger_width <= 2)) p.push_back("finger_width must be in [0.1, 2]");
  if (!(wide_rope_length > rope_length && wide_rope_length <= 6)) p.push_back("wide_rope_length must be in (rope_length, 6]");
  if (!(wide_rise_eps >= 0 && wide_rise_eps <= 1)) p.push_back("wide_rise_eps must be in [0, 1]");
  if (!(wide_base >= 0 && wide_base <= 3)) p.push_back("wide_base must be in [0, 3]");
  if (!(block_ratio >= 0 && block_ratio <= 1)) p.push_back("block_ratio must be in [0, 1]");
  if (!(notch_depth >= 0 && notch_depth <= 1)) p.push_back("notch_depth must be in [0, 1]");
  if (!(finger_width_m > 0 && finger_width_m <= 0.1)) p.push_back("finger_width_m must be in (0, 0.1]");
  return p;
}

std::string ToString(FingerMethod method) { return method == FingerMethod::kThreshold ? "threshold" : "lasso"; }

std::optional<FingerMethod> FingerMethodFromString(std::string_view name) {
  if (name == "threshold") return FingerMethod::kThreshold;
  if (name == "lasso") return FingerMethod::kLasso;
  return std::nullopt;
}

double CenterDistanceCurve::ImageAngleDeg(double curve_angle_deg) const {
  return Wrap360(wrist_angle_deg + curve_angle_deg);
}

CenterDistanceCurve ComputeCenterDistanceCurve(const HandObservation& hand, const CurveParams& params) {
  ThrowIfInvalid(params.Validate(), "ComputeCenterDistanceCurve");
  CenterDistanceCurve curve;
  curve.step_deg = params.step_deg;
  const std::vector<cv::Point>& contour = hand.contour;
  if (contour.size() < 3 || !(hand.palm_radius_px > 0)) return curve;
  const cv::Point2d c = hand.palm_center_px;
  curve.center_px = c;
  curve.radius_px = hand.palm_radius_px;
  if (hand.metric && hand.palm_radius_m > 0) curve.metres_per_px = hand.palm_radius_m / hand.palm_radius_px;
  const int n_contour = static_cast<int>(contour.size());

  // The wrist direction and the arc to walk (from wrist_a to wrist_b, away from the cut).
  cv::Point2d wrist_dir = -hand.axis_dir;
  int first = 0, count = n_contour;
  if (hand.wrist_found) {
    const cv::Point2d mid = 0.5 * (hand.wrist_a_px + hand.wrist_b_px);
    if (cv::norm(mid - c) > 1e-9) wrist_dir = (mid - c) / cv::norm(mid - c);
    auto nearest = [&](cv::Point2d q) {
      int best = 0;
      double best_d = 1e300;
      for (int i = 0; i < n_contour; ++i) {
        const double d = cv::norm(cv::Point2d(contour[i]) - q);
        if (d < best_d) best_d = d, best = i;
      }
      return best;
    };
    const int ia = nearest(hand.wrist_a_px), ib = nearest(hand.wrist_b_px);
    // Two arcs a->b (forward) and b->a; the wrist cut is the one whose points lie nearer the cut's
    // midpoint on average (a straight line), the hand is the other.
    auto arc_mean_dist = [&](int from, int len) {
      double s = 0;
      for (int k = 0; k <= len; ++k) s += cv::norm(cv::Point2d(contour[(from + k) % n_contour]) - mid);
      return s / (len + 1);
    };
    const int len_ab = (ib - ia + n_contour) % n_contour;
    const int len_ba = n_contour - len_ab;
    if (arc_mean_dist(ia, len_ab) >= arc_mean_dist(ib, len_ba)) {
      first = ia, count = len_ab + 1;
    } else {
      first = ib, count = len_ba + 1;
    }
  }
  curve.wrist_angle_deg = Wrap360(ImageAngle(wrist_dir));

  const int bins = std::max(1, static_cast<int>(std::lround(360.0 / params.step_deg)));
  curve.step_deg = 360.0 / bins;
  curve.distance.assign(bins, 0.0);
  curve.point_px.assign(bins, c);
  curve.filled.assign(bins, false);
  auto rel_angle = [&](cv::Point2d p) { return Wrap360(ImageAngle(p - c) - curve.wrist_angle_deg); };
  auto put = [&](int bin, double dist, cv::Point2d p) {
    bin = ((bin % bins) + bins) % bins;
    if (!curve.filled[bin] || dist > curve.distance[bin]) {
      curve.distance[bin] = dist;
      curve.point_px[bin] = p;
      curve.filled[bin] = true;
    }
  };
  const bool closed = !hand.wrist_found;
  curve.walk_closed = closed;
  for (int k = 0; k < count; ++k) {
    const cv::Point2d q(contour[(first + k) % n_contour]);
    curve.walk_px.push_back(q);
    curve.walk_distance.push_back(cv::norm(q - c) / curve.radius_px);
    curve.walk_angle_deg.push_back(rel_angle(q));
  }
  const int segments = closed ? count : count - 1;
  for (int k = 0; k < segments; ++k) {
    const cv::Point2d p0(contour[(first + k) % n_contour]);
    const cv::Point2d p1(contour[(first + k + 1) % n_contour]);
    const double a0 = rel_angle(p0);
    double da = rel_angle(p1) - a0;
    if (da > 180) da -= 360;
    if (da < -180) da += 360;
    const double d0 = cv::norm(p0 - c) / curve.radius_px;
    // Bin centres crossed between a0 and a0 + da; always the bin of p0 itself.
    put(static_cast<int>(std::floor(a0 / curve.step_deg)), d0, p0);
    const double lo = std::min(a0, a0 + da), hi = std::max(a0, a0 + da);
    const int b_lo = static_cast<int>(std::ceil(lo / curve.step_deg - 0.5));
    const int b_hi = static_cast<int>(std::floor(hi / curve.step_deg - 0.5));
    for (int b = b_lo; b <= b_hi; ++b) {
      const double centre = (b + 0.5) * curve.step_deg;
      const double t = std::abs(da) < 1e-12 ? 0.0 : std::clamp((centre - a0) / da, 0.0, 1.0);
      const cv::Point2d p = p0 + t * (p1 - p0);
      put(b, cv::norm(p - c) / curve.radius_px, p);
    }
  }
  return curve;
}

std::vector<FingerSegment> FindFingersThreshold(const CenterDistanceCurve& curve, const FingerParams& params) {
  ThrowIfInvalid(params.Validate(), "FindFingersThreshold");
  std::vector<FingerSegment> out;
  const int n = static_cast<int>(curve.distance.size());
  const double step_rad = curve.step_deg * kDeg;
  int i = 0;
  while (i < n) {
    if (!(curve.filled[i] && curve.distance[i] > params.threshold)) {
      ++i;
      continue;
    }
    FingerSegment s;
    s.begin = i;
    s.tip = i;
    while (i < n && curve.filled[i] && curve.distance[i] > params.threshold) {
      if (curve.distance[i] > curve.distance[s.tip]) s.tip = i;
      s.area += (curve.distance[i] - params.threshold) * step_rad;
      ++i;
    }
    s.end = i - 1;
    s.tip_distance = curve.distance[s.tip];
    s.height = s.tip_distance - params.threshold;
    // The tip: the centroid of the segment's points within tip_band of its maximum (a flat or
    // rounded end is not biased to one corner).
    cv::Point2d sum(0, 0);
    int m = 0;
    for (int k = s.begin; k <= s.end; ++k) {
      if (curve.distance[k] >= s.tip_distance - params.tip_band) sum += curve.point_px[k], ++m;
    }
    s.tip_px = sum / std::max(1, m);
    const double tip_angle = curve.AngleDeg(s.tip);
    if (tip_angle >= params.wrist_margin_deg && tip_angle <= 360 - params.wrist_margin_deg) out.push_back(s);
  }
  if (static_cast<int>(out.size()) > params.max_fingers) {
    std::sort(out.begin(), out.end(), [](const FingerSegment& a, const FingerSegment& b) { return a.area > b.area; });
    out.resize(params.max_fingers);
    std::sort(out.begin(), out.end(), [](const FingerSegment& a, const FingerSegment& b) { return a.tip < b.tip; });
  }
  return out;
}

// The Lasso sweep (the contour paper, Algorithm 2, as read here), along the contour walk: from each
// peak of the distance (farthest first) the rope's two cursors walk down the contour on either side,
// the side whose next point is higher first, so the rope hangs level. A side is suspended when the
// contour rises beyond it (a valley between fingers) or the walk ends. The sweep stops when the rope,
// the distance between the two cursors' points, reaches its length (it has tightened around the
// finger's root), or when both sides are suspended (it hit bottom). A finger is a pillar the rope
// closed on that is min_height long (tip to the rope's midpoint) and about a finger wide (its area
// / length >= min_mean_width x rope): a noise spike is too thin and the rope slides off it, a bump
// is too short. Points inside an accepted finger are not swept again, so the pass is linear in
// practice. Walking the contour rather than the angular curve keeps oblique fingers (a thumb) intact:
// along the contour the cursors stay on the finger's two sides.
std::vector<FingerSegment> FindFingersLasso(const CenterDistanceCurve& curve, const FingerParams& params) {
  ThrowIfInvalid(params.Validate(), "FindFingersLasso");
  std::vector<FingerSegment> out;
  const int n = static_cast<int>(curve.walk_distance.size());
  if (n < 5 || curve.distance.empty()) return out;
  const std::vector<double>& d = curve.walk_distance;
  const std::vector<cv::Point2d>& pt = curve.walk_px;
  const bool closed = curve.walk_closed;
  auto idx = [&](int i) { return closed ? ((i % n) + n) % n : i; };
  auto valid = [&](int i) { return closed || (i >= 0 && i < n); };
  // Peaks: maxima within a window of about half a rope along the contour.
  const int window = std::max(2, static_cast<int>(std::lround(0.5 * params.rope_length * curve.radius_px)));
  std::vector<int> peaks;
  for (int i = 0; i < n; ++i) {
    if (d[i] < params.min_tip) continue;
    bool is_max = true;
    for (int k = -window; k <= window && is_max; ++k) {
      if (k == 0 || !valid(i + k)) continue;
      const double v = d[idx(i + k)];
      is_max = k < 0 ? v <= d[i] : v < d[i];
    }
    if (is_max) peaks.push_back(i);
  }
  std::sort(peaks.begin(), peaks.end(), [&](int a, int b) { return d[a] > d[b]; });
  std::vector<bool> taken(n, false);
  const int bins = static_cast<int>(curve.distance.size());
  auto bin_of = [&](int i) { return std::clamp(static_cast<int>(curve.walk_angle_deg[i] / curve.step_deg), 0, bins - 1); };
  // The sweep from peak p: the rope's ends l <= p <= r (unwrapped indices).
  auto sweep = [&](int p, double rope, double rise, double base, int& l, int& r) {
    l = p, r = p;
    int steps = 0;
    while (steps++ < n) {
      const bool l_susp = !valid(l - 1) || taken[idx(l - 1)] || d[idx(l - 1)] > d[idx(l)] + rise || d[idx(l - 1)] < base;
      const bool r_susp = !valid(r + 1) || taken[idx(r + 1)] || d[idx(r + 1)] > d[idx(r)] + rise || d[idx(r + 1)] < base;
      if (l_susp && r_susp) break;
      if (!l_susp && (r_susp || d[idx(l - 1)] >= d[idx(r + 1)])) {
        --l;
      } else {
        ++r;
      }
      if (r - l + 1 >= n) break;
      if (cv::norm(pt[idx(l)] - pt[idx(r)]) / curve.radius_px >= rope) break;  // tightened
    }
  };
  auto near_wrist = [&](int p) {
    const double tip_angle = curve.walk_angle_deg[p];
    return !closed && (tip_angle < params.wrist_margin_deg || tip_angle > 360 - params.wrist_margin_deg);
  };
  auto bin_of_px = [&](cv::Point2d q) {
    const double a = Wrap360(std::atan2(-(q.y - curve.center_px.y), q.x - curve.center_px.x) / kDeg - curve.wrist_angle_deg);
    return std::clamp(static_cast<int>(a / curve.step_deg), 0, bins - 1);
  };
  // The finger on the walk l..r with its tip at peak p: the tip is the centroid of its points within
  // tip_band of the peak; its points are taken (not swept again). The caller sets the area.
  auto take_finger = [&](int l, int r, int p, double height) {
    FingerSegment s;
    s.walk_begin = idx(l);
    s.walk_end = idx(r);
    s.walk_tip = p;
    cv::Point2d sum(0, 0);
    int m = 0;
    for (int i = l; i <= r; ++i) {
      if (d[idx(i)] >= d[p] - params.tip_band) sum += pt[idx(i)], ++m;
    }
    s.tip_px = sum / std::max(1, m);
    s.tip_distance = d[p];
    s.height = height;
    s.tip = bin_of_px(s.tip_px);
    s.begin = s.end = s.tip;
    for (int i = l; i <= r; ++i) {
      taken[idx(i)] = true;
      s.begin = std::min(s.begin, bin_of(idx(i)));
      s.end = std::max(s.end, bin_of(idx(i)));
    }
    return s;
  };
  for (int p : peaks) {
    if (taken[p] || near_wrist(p)) continue;
    int l = p, r = p;
    sweep(p, params.rope_length, params.rise_eps, -1.0, l, r);
    const cv::Point2d mid = 0.5 * (pt[idx(l)] + pt[idx(r)]);
    const double length = cv::norm(pt[p] - mid) / curve.radius_px;
    if (length < params.min_height) continue;
    std::vector<cv::Point2f> poly;
    for (int i = l; i <= r; ++i) poly.emplace_back(pt[idx(i)]);
    const double area = cv::contourArea(poly) / (curve.radius_px * curve.radius_px);
    if (area / length < params.min_mean_width * params.rope_length) continue;
    FingerSegment s = take_finger(l, r, p, length);
    // The FEMD weight: the pillar's area in palm radii squared, over the ring of radius ~ tip.
    s.area = area / std::max(1.0, s.tip_distance);
    out.push_back(s);
  }
  // Touching fingers (a flat hand, fingers held together): the rope hangs on the block's outer
  // fingers only; an inner finger's tip is a peak left over between two notches. A peak left over
  // is a finger when it reaches block_ratio of the farthest accepted tip, both sides fall by
  // notch_depth to a notch (or an accepted finger) within 1.5 finger widths of it, the notches lie a
  // finger's width apart, and it is at least 0.7 finger widths from every accepted tip. Finger
  // widths in metres when the depth is metric (the palm radius in pixels is unsteady on a flat
  // hand, whose adducted thumb widens the palm), else in palm radii.
  if (params.block_ratio > 0 && !out.empty()) {
    double d_max = 0;
    for (const FingerSegment& s : out) d_max = std::max(d_max, s.tip_distance);
    const double finger_px = curve.metres_per_px > 0 ? params.finger_width_m / curve.metres_per_px
                                                     : params.finger_width * curve.radius_px;
    for (int p : peaks) {
      if (taken[p] || near_wrist(p) || d[p] < std::max(params.min_tip, params.block_ratio * d_max)) continue;
      auto walk_down = [&](int step) {
        int q = p;
        while (valid(q + step) && !taken[idx(q + step)] && d[idx(q + step)] <= d[idx(q)] + params.rise_eps &&
               cv::norm(pt[idx(q + step)] - pt[p]) <= 1.5 * finger_px) {
          q += step;
        }
        return q;
      };
      const int l = walk_down(-1), r = walk_down(+1);
      const double notch_l = d[p] - d[idx(l)], notch_r = d[p] - d[idx(r)];
      // A notch shallower than kMinNotchPx is the contour's noise (a small, far hand's outline).
      const double notch_min = std::max(params.notch_depth, kMinNotchPx / curve.radius_px);
      if (notch_l < notch_min || notch_r < notch_min) continue;
      const double width = cv::norm(pt[idx(l)] - pt[idx(r)]);
      if (width < 0.5 * finger_px || width > 1.6 * finger_px) continue;
      bool apart = true;
      for (const FingerSegment& s : out) apart = apart && cv::norm(s.tip_px - pt[p]) >= 0.7 * finger_px;
      if (!apart) continue;
      FingerSegment s = take_finger(l, r, p, std::min(notch_l, notch_r));
      std::vector<cv::Point2f> poly;
      for (int i = l; i <= r; ++i) poly.emplace_back(pt[idx(i)]);
      s.area = cv::contourArea(poly) / (curve.radius_px * curve.radius_px) / std::max(1.0, s.tip_distance);
      out.push_back(s);
    }
  }
  if (params.split_wide) {
    for (int p : peaks) {
      if (taken[p] || near_wrist(p)) continue;
      int l = p, r = p;
      sweep(p, params.wide_rope_length, params.wide_rise_eps, params.wide_base, l, r);
      const cv::Point2d mid = 0.5 * (pt[idx(l)] + pt[idx(r)]);
      const double length = cv::norm(pt[p] - mid) / curve.radius_px;
      if (length < params.min_height || r - l < 4) continue;
      std::vector<cv::Point2f> poly;
      for (int i = l; i <= r; ++i) poly.emplace_back(pt[idx(i)]);
      const double area = cv::contourArea(poly) / (curve.radius_px * curve.radius_px);
      if (area / length < params.min_mean_width * params.rope_length) continue;
      // The pillar's width across its axis (rope midpoint -> peak) over its upper half gives the
      // number of fingers; it is split into that many equal strips, each strip's tip its point
      // farthest along the axis.
      const cv::Point2d axis = (pt[p] - mid) / (length * curve.radius_px);
      const cv::Point2d across(-axis.y, axis.x);
      double t_lo = 1e300, t_hi = -1e300;
      for (int i = l; i <= r; ++i) {
        const cv::Point2d q = pt[idx(i)] - mid;
        if (q.dot(axis) < 0.5 * length * curve.radius_px) continue;
        t_lo = std::min(t_lo, q.dot(across));
        t_hi = std::max(t_hi, q.dot(across));
      }
      if (!(t_hi > t_lo)) continue;
      const int count = std::min(params.max_fingers,
                                 static_cast<int>(std::lround((t_hi - t_lo) / curve.radius_px / params.finger_width)));
      if (count < 2) continue;
      const double strip = (t_hi - t_lo) / count;
      for (int k = 0; k < count; ++k) {
        int best = -1;
        double best_h = -1e300;
        for (int i = l; i <= r; ++i) {
          const cv::Point2d q = pt[idx(i)] - mid;
          const double t = q.dot(across);
          if (t < t_lo + k * strip || t > t_lo + (k + 1) * strip) continue;
          if (q.dot(axis) > best_h) best_h = q.dot(axis), best = i;
        }
        if (best < 0) continue;
        FingerSegment s;
        cv::Point2d sum(0, 0);
        int m = 0;
        for (int i = l; i <= r; ++i) {
          const cv::Point2d q = pt[idx(i)] - mid;
          const double t = q.dot(across);
          if (t < t_lo + k * strip || t > t_lo + (k + 1) * strip) continue;
          if (q.dot(axis) >= best_h - params.tip_band * curve.radius_px) sum += pt[idx(i)], ++m;
        }
        s.tip_px = sum / std::max(1, m);
        s.walk_begin = idx(l);
        s.walk_end = idx(r);
        s.walk_tip = idx(best);
        s.tip_distance = d[idx(best)];
        s.height = best_h / curve.radius_px;
        s.tip = s.begin = s.end = bin_of_px(s.tip_px);
        s.area = area / count / std::max(1.0, s.tip_distance);
        out.push_back(s);
      }
      for (int i = l; i <= r; ++i) taken[idx(i)] = true;
    }
  }
  if (static_cast<int>(out.size()) > params.max_fingers) {
    std::sort(out.begin(), out.end(), [](const FingerSegment& a, const FingerSegment& b) { return a.height > b.height; });
    out.resize(params.max_fingers);
  }
  std::sort(out.begin(), out.end(), [&](const FingerSegment& a, const FingerSegment& b) {
    return curve.walk_angle_deg[a.walk_tip] < curve.walk_angle_deg[b.walk_tip];
  });
  return out;
}

std::vector<FingerSegment> FindFingers(const CenterDistanceCurve& curve, const FingerParams& params) {
  return params.method == FingerMethod::kThreshold ? FindFingersThreshold(curve, params)
                                                   : FindFingersLasso(curve, params);
}

namespace {

// Median of the valid depth readings (raw units) in the 5x5 window around q that lie inside the hand
// mask; 0 when there are fewer than `min_count`.
uint16_t MedianReadingNear(cv::Point2d q, const HandObservation& hand, const HandDepth& depth, size_t min_count,
                           std::vector<uint16_t>& vals) {
  vals.clear();
  for (int dr = -2; dr <= 2; ++dr) {
    for (int dc = -2; dc <= 2; ++dc) {
      const int r = static_cast<int>(std::lround(q.y)) + dr, c = static_cast<int>(std::lround(q.x)) + dc;
      if (r < 0 || c < 0 || r >= depth.depth.rows || c >= depth.depth.cols) continue;
      const int mr = r - hand.bbox_px.y, mc = c - hand.bbox_px.x;
      if (!hand.mask.empty() && (mr < 0 || mc < 0 || mr >= hand.mask.rows || mc >= hand.mask.cols ||
                                 hand.mask.at<uint8_t>(mr, mc) == 0)) {
        continue;
      }
      const uint16_t v = depth.depth.at<uint16_t>(r, c);
      if (v > 0) vals.push_back(v);
    }
  }
  if (vals.size() < std::max<size_t>(1, min_count)) return 0;
  std::nth_element(vals.begin(), vals.begin() + vals.size() / 2, vals.end());
  return vals[vals.size() / 2];
}

}  // namespace

std::vector<Fingertip> MakeFingertips(const CenterDistanceCurve& curve, const std::vector<FingerSegment>& segments,
                                      const HandObservation& hand, const HandDepth& depth) {
  std::vector<Fingertip> tips;
  const bool metric = !depth.depth.empty() && depth.depth_unit_m > 0 && depth.depth.type() == CV_16UC1;
  std::vector<uint16_t> vals;
  vals.reserve(25);
  for (const FingerSegment& s : segments) {
    Fingertip t;
    t.px = s.tip_px;
    t.angle_deg = std::atan2(-(t.px.y - curve.center_px.y), t.px.x - curve.center_px.x) / kDeg;
    if (t.angle_deg < 0) t.angle_deg += 360;
    t.length = s.tip_distance - 1.0;
    if (!depth.depth.empty()) {
      // A tip on the image's outermost pixels is where the finger leaves the image.
      t.clipped = t.px.x < 1.0 || t.px.y < 1.0 || t.px.x > depth.depth.cols - 2.0 || t.px.y > depth.depth.rows - 2.0;
    }
    if (metric) {
      // Median of valid readings within 2 px of the tip that lie inside the hand mask; the contour
      // pixel itself often carries a mixed (edge) reading, so step 2 px towards the palm centre first.
      // Without a reading there (a hole at the tip, a tip nearer than the sensor's range), the first
      // window along the finger towards the palm centre, within one palm radius, with 3 readings.
      cv::Point2d dir = curve.center_px - t.px;
      const double len = cv::norm(dir);
      if (len > 0) dir *= 1.0 / len;
      const double reach = std::min(len, std::max(2.0, curve.radius_px));
      uint16_t v = MedianReadingNear(t.px + dir * std::min(2.0, len), hand, depth, 1, vals);
      for (double step = 3.0; v == 0 && step <= reach; step += 1.0) {
        v = MedianReadingNear(t.px + dir * step, hand, depth, 3, vals);
      }
      if (v > 0) t.m = BackProject(depth.intrinsics, t.px.x, t.px.y, v * depth.depth_unit_m);
    }
    tips.push_back(t);
  }
  return tips;
}

HandObservation AddFingertips(const HandObservation& hand, const HandDepth& depth, const CurveParams& curve_params,
                              const FingerParams& finger_params) {
  HandObservation out = hand;
  const CenterDistanceCurve curve = ComputeCenterDistanceCurve(hand, curve_params);
  const std::vector<FingerSegment> segments = FindFingers(curve, finger_params);
  out.fingertips = MakeFingertips(curve, segments, hand, depth);
  out.finger_count = static_cast<int>(out.fingertips.size());
  return out;
}

}  // namespace rgbdhand
