#include "rgbdhand/hand_shape.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <optional>
#include <utility>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "internal/components.h"
#include "internal/hand_shape_internal.h"
#include "rgbdhand/error.h"

namespace rgbdhand {

namespace internal {

cv::Mat CityBlock(const cv::Mat& padded) {
  cv::Mat l1;
  const bool small = std::min(padded.rows, padded.cols) < 2 * 255;
  cv::distanceTransform(padded, l1, cv::DIST_L1, 3, small ? CV_8U : CV_32F);
  if (!small) l1.convertTo(l1, CV_32S);
  return l1;
}

NearMaxDistance DistanceNearMax(const cv::Mat& padded, const cv::Mat& l1, double plateau, std::initializer_list<cv::Point> keep) {
  double d1 = 0;
  cv::minMaxLoc(l1, nullptr, &d1);
  const double bound = plateau * d1 / std::sqrt(2.0) * (1 - 1e-6) - 1e-3;
  cv::Mat candidates;
  cv::compare(l1, std::max(0.0, std::ceil(bound)), candidates, cv::CMP_GE);
  for (const cv::Point& q : keep) candidates.at<uint8_t>(q) = 255;
  NearMaxDistance out;
  out.box = cv::boundingRect(candidates);
  const int grow = static_cast<int>(d1) + 1;
  const cv::Rect work = cv::Rect(out.box.x - grow, out.box.y - grow, out.box.width + 2 * grow, out.box.height + 2 * grow) &
                        cv::Rect(0, 0, padded.cols, padded.rows);
  cv::Mat part;
  cv::distanceTransform(padded(work), part, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  out.dist = cv::Mat(out.box.size(), CV_32F, cv::Scalar(0));
  part(out.box - work.tl()).copyTo(out.dist, candidates(out.box));
  return out;
}

}  // namespace internal

namespace {

using internal::CityBlock;
using internal::DistanceNearMax;

constexpr int kPad = 1;  // Background border around every working mask (distance transform, contours).

double Dot(const cv::Point2d& a, const cv::Point2d& b) { return a.x * b.x + a.y * b.y; }

/// 0/255 copy of `mask` (non-zero = in) with a kPad background border.
cv::Mat PaddedBinary(const cv::Mat& mask) {
  cv::Mat padded(mask.rows + 2 * kPad, mask.cols + 2 * kPad, CV_8UC1, cv::Scalar(0));
  cv::Mat inner = padded(cv::Rect(kPad, kPad, mask.cols, mask.rows));
  cv::compare(mask, 0, inner, cv::CMP_NE);
  return padded;
}

/// Distance transform of a padded mask (float, exact L2).
cv::Mat Distance(const cv::Mat& padded) {
  cv::Mat dist;
  cv::distanceTransform(padded, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  return dist;
}

/// The maximum of `dist`; among equal maxima the one nearest their centroid (a stable, symmetric
/// choice: minMaxLoc alone would take the first in scan order).
PalmCenter MaxOfDistance(const cv::Mat& dist, double plateau = 1.0, cv::Point offset = {0, 0}) {
  double max_value = 0;
  cv::minMaxLoc(dist, nullptr, &max_value);
  PalmCenter out;
  if (max_value <= 0) return out;
  const float threshold = static_cast<float>(max_value * plateau) - 1e-4f;
  // Coordinates are those of the whole image `dist` is a box of (at `offset`): the same sums, in
  // the same order, as over the whole image, whose pixels outside the box lie below the threshold.
  double sum_c = 0, sum_r = 0;
  int n = 0;
  for (int r = 0; r < dist.rows; ++r) {
    const float* d = dist.ptr<float>(r);
    for (int c = 0; c < dist.cols; ++c) {
      if (d[c] >= threshold) {
        sum_c += c + offset.x;
        sum_r += r + offset.y;
        ++n;
      }
    }
  }
  const cv::Point2d mean(sum_c / n, sum_r / n);
  double best = 1e300;
  cv::Point best_px;
  for (int r = 0; r < dist.rows; ++r) {
    const float* d = dist.ptr<float>(r);
    for (int c = 0; c < dist.cols; ++c) {
      if (d[c] < threshold) continue;
      const int x = c + offset.x, y = r + offset.y;
      const double e = (x - mean.x) * (x - mean.x) + (y - mean.y) * (y - mean.y);
      if (e < best) {
        best = e;
        best_px = {c, r};
      }
    }
  }
  out.px = cv::Point2d(best_px + offset);
  out.radius_px = dist.at<float>(best_px);
  out.found = true;
  return out;
}

PalmCenter MaxOfDistance(const internal::NearMaxDistance& near, double plateau) {
  return MaxOfDistance(near.dist, plateau, near.box.tl());
}

/// The erosion centre from the city-block transform of the padded mask, radius_px left 0, and the
/// pixel whose distance is the radius (the centre rounded, or the remainder's pixel nearest it).
std::pair<PalmCenter, cv::Point> ErosionCenterOfL1(const cv::Mat& l1, double stop_fraction) {
  PalmCenter out;
  // Eroding k times with the 3x3 cross leaves exactly the pixels whose city-block (L1) distance to
  // the background exceeds k (k crosses add up to the L1 ball of radius k; the padding is
  // background), so one exact L1 distance transform gives the area after every erosion at once,
  // instead of one cv::erode and one count per step.
  const bool small = l1.type() == CV_8U;
  double max_value = 0;
  cv::minMaxLoc(l1, nullptr, &max_value);
  // at_least[v]: pixels with distance >= v.
  std::vector<int> at_least(static_cast<size_t>(max_value) + 2, 0);
  const auto Count = [&]<class T>(T) {
    for (int r = 0; r < l1.rows; ++r) {
      const T* d = l1.ptr<T>(r);
      for (int c = 0; c < l1.cols; ++c) ++at_least[static_cast<size_t>(d[c])];
    }
  };
  if (small) {
    Count(uint8_t{});
  } else {
    Count(int{});
  }
  for (size_t v = at_least.size() - 1; v-- > 0;) at_least[v] += at_least[v + 1];
  const auto AreaAfter = [&](int erosions) {  // pixels left after `erosions` erosions
    const size_t v = static_cast<size_t>(erosions) + 1;
    return v < at_least.size() ? at_least[v] : 0;
  };
  const int area = AreaAfter(0);
  if (area == 0) return {out, cv::Point()};
  const double stop_area = stop_fraction * area;
  int erosions = 0;
  int current_area = area;
  while (current_area > stop_area) {
    const int next_area = AreaAfter(erosions + 1);
    if (next_area == 0) break;
    ++erosions;
    current_area = next_area;
  }
  cv::Mat current;
  cv::compare(l1, erosions, current, cv::CMP_GT);
  // The largest piece left (erosion can split a hand into palm and a thick finger).
  cv::Mat labels;
  const int n = cv::connectedComponents(current, labels, 8, CV_32S);
  const std::vector<internal::ComponentStats> stats = internal::StatsOfLabels(labels, n);
  int best = 1;
  for (int i = 2; i < n; ++i) {
    if (stats[static_cast<size_t>(i)].area > stats[static_cast<size_t>(best)].area) best = i;
  }
  cv::Point2d centre = stats[static_cast<size_t>(best)].Centroid();
  cv::Point pixel(static_cast<int>(std::lround(centre.x)), static_cast<int>(std::lround(centre.y)));
  if (labels.at<int>(pixel) != best) {
    // A non-convex remainder: take its pixel nearest the centroid.
    double best_e = 1e300;
    for (int r = 0; r < labels.rows; ++r) {
      const int* l = labels.ptr<int>(r);
      for (int c = 0; c < labels.cols; ++c) {
        if (l[c] != best) continue;
        const double e = (c - centre.x) * (c - centre.x) + (r - centre.y) * (r - centre.y);
        if (e < best_e) {
          best_e = e;
          pixel = cv::Point(c, r);
        }
      }
    }
    centre = pixel;
  }
  out.px = centre;
  out.found = true;
  return {out, pixel};
}

PalmCenter ErosionCenterPadded(const cv::Mat& padded, const cv::Mat& dist, double stop_fraction) {
  auto [out, pixel] = ErosionCenterOfL1(CityBlock(padded), stop_fraction);
  if (out.found) out.radius_px = dist.at<float>(pixel);
  return out;
}

PalmCenter Unpad(PalmCenter p) {
  p.px -= cv::Point2d(kPad, kPad);
  return p;
}

/// Cleans a padded 0/255 mask in place of a copy (see CleanHandMask).
cv::Mat CleanPadded(const cv::Mat& padded_in, const HandShapeParams& params) {
  cv::Mat padded = padded_in;
  if (params.closing_kernel_px > 1) {
    // Closing needs room to dilate: pad by the kernel radius so shapes at the border close too.
    const int k = params.closing_kernel_px;
    const int extra = k / 2;
    cv::Mat big;
    cv::copyMakeBorder(padded, big, extra, extra, extra, extra, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::morphologyEx(big, big, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
    padded = big(cv::Rect(extra, extra, padded.cols, padded.rows)).clone();
    // Keep the 1-pixel background frame.
    padded.row(0).setTo(0);
    padded.row(padded.rows - 1).setTo(0);
    padded.col(0).setTo(0);
    padded.col(padded.cols - 1).setTo(0);
  }
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(padded, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  cv::Mat out(padded.size(), CV_8UC1, cv::Scalar(0));
  if (contours.empty()) return out;
  size_t longest = 0;
  for (size_t i = 1; i < contours.size(); ++i) {
    if (contours[i].size() > contours[longest].size()) longest = i;
  }
  const double min_chain = params.min_chain_fraction * static_cast<double>(contours[longest].size());
  for (size_t i = 0; i < contours.size(); ++i) {
    const bool keep = params.keep_only_longest ? i == longest : static_cast<double>(contours[i].size()) >= min_chain;
    if (!keep) continue;
    if (params.min_blob_area_px > 0 && i != longest && cv::contourArea(contours[i]) + contours[i].size() < params.min_blob_area_px) {
      continue;
    }
    cv::drawContours(out, contours, static_cast<int>(i), cv::Scalar(255), cv::FILLED, cv::LINE_8);
  }
  if (!params.fill_holes) cv::bitwise_and(out, padded, out);
  if (params.min_blob_area_px > 0 && cv::countNonZero(out) < params.min_blob_area_px) out.setTo(0);
  return out;
}

/// Centroid of the mask pixels on the border of the padded mask's inner area (the frame the mask
/// was cut from), or nullopt when fewer than `min_count` touch it.
std::optional<cv::Point2d> BorderTouch(const cv::Mat& padded, int min_count) {
  const int rows = padded.rows - 2 * kPad, cols = padded.cols - 2 * kPad;
  double sc = 0, sr = 0;
  int n = 0;
  const auto visit = [&](int r, int c) {
    if (padded.at<uint8_t>(r + kPad, c + kPad)) {
      sc += c;
      sr += r;
      ++n;
    }
  };
  for (int c = 0; c < cols; ++c) {
    visit(0, c);
    if (rows > 1) visit(rows - 1, c);
  }
  for (int r = 1; r + 1 < rows; ++r) {
    visit(r, 0);
    if (cols > 1) visit(r, cols - 1);
  }
  if (n < min_count) return std::nullopt;
  return cv::Point2d(sc / n + kPad, sr / n + kPad);
}

/// Direction from the palm centre to the fingers: the centroid of what an opening with a disc of
/// one palm radius removes (fingers are thinner than that; a palm, fist or forearm is not), when
/// that is a fair share of the mask and clearly off-centre. nullopt otherwise (a fist).
std::optional<cv::Point2d> FingerSide(const cv::Mat& work, const PalmCenter& palm) {
  const int d = std::max(3, static_cast<int>(std::lround(palm.radius_px)) | 1);
  cv::Mat opened, residue;
  cv::morphologyEx(work, opened, cv::MORPH_OPEN, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(d, d)));
  cv::subtract(work, opened, residue);
  const cv::Moments m = cv::moments(residue, true);
  const double palm_area = CV_PI * palm.radius_px * palm.radius_px;
  if (m.m00 < 0.1 * palm_area) return std::nullopt;
  const cv::Point2d v = cv::Point2d(m.m10 / m.m00, m.m01 / m.m00) - palm.px;
  if (std::hypot(v.x, v.y) < 0.5 * palm.radius_px) return std::nullopt;
  return v;
}

/// True when the end of `work` along `dir` (extent `extent_px` from the palm centre) looks like a
/// cut arm: the mask pixels within a thin cap at the extremity form one run across the axis at
/// least 0.75 palm radii wide.
bool ArmLikeEnd(const cv::Mat& work, const PalmCenter& palm, cv::Point2d dir, double extent_px) {
  const cv::Point2d perp(-dir.y, dir.x);
  const double cap = std::max(1.5, 0.12 * palm.radius_px);
  std::vector<double> across;
  for (int r = 0; r < work.rows; ++r) {
    const uint8_t* w = work.ptr<uint8_t>(r);
    for (int c = 0; c < work.cols; ++c) {
      if (!w[c]) continue;
      const cv::Point2d p = cv::Point2d(c, r) - palm.px;
      if (Dot(p, dir) >= extent_px - cap) across.push_back(Dot(p, perp));
    }
  }
  if (across.empty()) return false;
  std::sort(across.begin(), across.end());
  for (size_t i = 1; i < across.size(); ++i) {
    if (across[i] - across[i - 1] > 1.5) return false;  // two or more runs: fingertips
  }
  return across.back() - across.front() >= 0.75 * palm.radius_px;
}

/// How far the mask reaches along `forearm` from the palm centre (pixels).
double MaskExtent(const cv::Mat& work, cv::Point2d centre, cv::Point2d forearm) {
  double extent = 0;
  for (int r = 0; r < work.rows; ++r) {
    const uint8_t* w = work.ptr<uint8_t>(r);
    for (int c = 0; c < work.cols; ++c) {
      if (w[c]) extent = std::max(extent, Dot(cv::Point2d(c, r) - centre, forearm));
    }
  }
  return extent;
}

struct Narrowing {
  double extent_px;  ///< MaskExtent, from the same pass
  double cut_t;      ///< the wrist's distance along the forearm
};

/// How far along `forearm` from the palm centre the mask first narrows below `fraction` of the
/// palm's width (two palm radii): the width of each one-pixel slab across the axis, from 0.6 palm
/// radii (past the middle of the palm circle) on. Beyond the mask's extent it is empty, which
/// counts as narrow. The answer is the slab's near edge, at most `max_radii` palm radii. One pass
/// over the mask also gives the extent.
Narrowing WristNarrowing(const cv::Mat& work, const PalmCenter& palm, cv::Point2d forearm, double fraction,
                         double max_radii) {
  const double max_t = max_radii * palm.radius_px;
  const int slabs = static_cast<int>(std::ceil(max_t)) + 2;
  std::vector<double> lo(static_cast<size_t>(slabs), 1e300), hi(static_cast<size_t>(slabs), -1e300);
  const cv::Point2d perp(-forearm.y, forearm.x);
  double extent = 0;
  for (int r = 0; r < work.rows; ++r) {
    const uint8_t* w = work.ptr<uint8_t>(r);
    for (int c = 0; c < work.cols; ++c) {
      if (!w[c]) continue;
      const cv::Point2d q = cv::Point2d(c, r) - palm.px;
      const double t = Dot(q, forearm);
      extent = std::max(extent, t);
      const long b = std::lround(t);
      if (b < 0 || b >= slabs) continue;
      const double s = Dot(q, perp);
      lo[static_cast<size_t>(b)] = std::min(lo[static_cast<size_t>(b)], s);
      hi[static_cast<size_t>(b)] = std::max(hi[static_cast<size_t>(b)], s);
    }
  }
  const double narrow = fraction * 2 * palm.radius_px;
  const int searched = std::min(slabs, static_cast<int>(std::ceil(std::min(extent, max_t))) + 2);
  for (int b = static_cast<int>(std::ceil(0.6 * palm.radius_px)); b < searched; ++b) {
    const size_t i = static_cast<size_t>(b);
    const double width = hi[i] >= lo[i] ? hi[i] - lo[i] + 1 : 0;
    if (width < narrow) return {extent, std::min(b - 0.5, max_t)};
  }
  return {extent, max_t};
}

/// The median reading of the mask's pixels in each one-pixel slab across the forearm direction,
/// slabs `first` .. `first + count - 1` (distance along `forearm` from the palm centre, rounded),
/// and how many readings each has. `to_image` maps `work` to depth-image coordinates.
struct SlabDepths {
  long first = 0;
  std::vector<double> median;  ///< units; valid where readings > 0
  std::vector<int> readings;
  bool Has(long t, int min_readings) const {
    return t >= first && t < first + static_cast<long>(median.size()) && readings[static_cast<size_t>(t - first)] >= min_readings;
  }
  double At(long t) const { return median[static_cast<size_t>(t - first)]; }
  /// Mean of the slabs in [from, to] with at least `min_readings`; nullopt when there is none.
  std::optional<double> Mean(long from, long to, int min_readings) const {
    double sum = 0;
    int n = 0;
    for (long t = from; t <= to; ++t) {
      if (Has(t, min_readings)) sum += At(t), ++n;
    }
    return n > 0 ? std::optional<double>(sum / n) : std::nullopt;
  }
};
SlabDepths DepthsAlong(const cv::Mat& work, const cv::Mat& depth, cv::Point2d to_image, cv::Point2d centre,
                       cv::Point2d forearm, long first, long count) {
  SlabDepths s;
  s.first = first;
  s.median.assign(static_cast<size_t>(std::max(0L, count)), 0);
  s.readings.assign(s.median.size(), 0);
  if (count <= 0) return s;
  // In each row the slabs' band is one run of columns: t = (c - cx) fx + (r - cy) fy within
  // [first - 0.5, first + count - 0.5]; one column more on each side, the rounding below decides.
  const double t_lo = first - 0.5, t_hi = first + count - 0.5;
  const int x0 = static_cast<int>(to_image.x), y0 = static_cast<int>(to_image.y);
  const int c_min = std::max(0, -x0), c_max = std::min(work.cols, depth.cols - x0);  // [c_min, c_max)
  const int r_min = std::max(0, -y0), r_max = std::min(work.rows, depth.rows - y0);
  std::vector<std::pair<int, uint16_t>> readings;  // (slab, reading)
  readings.reserve(static_cast<size_t>(count) * 16);
  for (int r = r_min; r < r_max; ++r) {
    const double base = (r - centre.y) * forearm.y;
    int from = c_min, to = c_max;
    if (std::abs(forearm.x) > 1e-9) {
      double a = centre.x + (t_lo - base) / forearm.x, b = centre.x + (t_hi - base) / forearm.x;
      if (a > b) std::swap(a, b);
      a = std::clamp(a, -2.0, work.cols + 2.0);  // (a nearly vertical axis puts them far out)
      b = std::clamp(b, -2.0, work.cols + 2.0);
      from = std::max(from, static_cast<int>(std::floor(a)) - 1);
      to = std::min(to, static_cast<int>(std::ceil(b)) + 2);
    } else if (base < t_lo - 1 || base > t_hi + 1) {
      continue;
    }
    const uint8_t* w = work.ptr<uint8_t>(r);
    const uint16_t* d = depth.ptr<uint16_t>(r + y0);
    for (int c = from; c < to; ++c) {
      if (!w[c] || !d[c + x0]) continue;
      const long b = std::lround(Dot(cv::Point2d(c, r) - centre, forearm)) - first;
      if (b >= 0 && b < count) readings.emplace_back(static_cast<int>(b), d[c + x0]);
    }
  }
  std::sort(readings.begin(), readings.end());  // by slab, then reading
  for (size_t i = 0; i < readings.size();) {
    size_t j = i;
    while (j < readings.size() && readings[j].first == readings[i].first) ++j;
    const auto b = static_cast<size_t>(readings[i].first);
    s.median[b] = readings[i + (j - i) / 2].second;
    s.readings[b] = static_cast<int>(j - i);
    i = j;
  }
  return s;
}

/// Slab medians count where they have this many readings at least.
constexpr int kSlabMinReadings = 3;
/// Slabs on each side of a wrist crease it is compared with.
constexpr int kWristCreaseSide = 2;
/// Slabs before a step of the forearm it is compared with.
constexpr int kWristStepBefore = 2;

/// The wrist crease (HandShapeParams::wrist_crease_m): the slab in [cut_t - before, cut_t + beyond]
/// palm radii (not past the mask's last slab) whose median lies farthest behind the mean of the
/// kWristCreaseSide slabs on each side, by at least `prominence_units` on both sides; the cut
/// moves to its middle (its pixels nearer the palm stay). cut_t when there is none.
double WristCrease(const cv::Mat& work, const cv::Mat& depth, cv::Point2d to_image, const PalmCenter& palm,
                   cv::Point2d forearm, double cut_t, double extent, double before_radii, double beyond_radii,
                   double prominence_units) {
  const long lo = static_cast<long>(std::ceil(cut_t - before_radii * palm.radius_px));
  const long hi = static_cast<long>(std::floor(std::min(cut_t + beyond_radii * palm.radius_px, extent - 1)));
  if (hi < lo) return cut_t;
  const SlabDepths s = DepthsAlong(work, depth, to_image, palm.px, forearm, lo - kWristCreaseSide,
                                   hi - lo + 1 + 2 * kWristCreaseSide);
  double best = -1e300;
  long best_t = 0;
  for (long t = lo; t <= hi; ++t) {
    if (!s.Has(t, kSlabMinReadings)) continue;
    const auto before = s.Mean(t - kWristCreaseSide, t - 1, kSlabMinReadings);
    const auto after = s.Mean(t + 1, t + kWristCreaseSide, kSlabMinReadings);
    if (!before || !after) continue;
    const double prominence = std::min(s.At(t) - *before, s.At(t) - *after);
    if (prominence > best) best = prominence, best_t = t;
  }
  return best >= prominence_units ? static_cast<double>(best_t) : cut_t;
}

/// The forearm behind the hand (HandShapeParams::wrist_step_m): the first slab from `from_radii`
/// palm radii to the mask's end whose median lies at least `step_units` behind the mean of the
/// kWristStepBefore slabs before it, and so does the next slab when it has a reading; the cut goes
/// just before it. A cut would remove at most `max_removed_radii` palm radii of the mask's length
/// (a stub of forearm); the first step is not searched nearer. nullopt when there is none.
std::optional<double> WristStep(const cv::Mat& work, const cv::Mat& depth, cv::Point2d to_image, const PalmCenter& palm,
                                cv::Point2d forearm, double extent, double from_radii, double max_removed_radii,
                                double step_units) {
  const long lo = static_cast<long>(
      std::ceil(std::max(from_radii * palm.radius_px, extent - max_removed_radii * palm.radius_px + 0.5)));
  const long hi = static_cast<long>(std::floor(extent));
  if (hi < lo) return std::nullopt;
  const SlabDepths s = DepthsAlong(work, depth, to_image, palm.px, forearm, lo - kWristStepBefore,
                                   hi - lo + 2 + kWristStepBefore);  // up to the slab after hi
  for (long t = lo; t <= hi; ++t) {
    if (!s.Has(t, kSlabMinReadings)) continue;
    const auto before = s.Mean(t - kWristStepBefore, t - 1, kSlabMinReadings);
    if (!before || s.At(t) - *before < step_units) continue;
    if (s.Has(t + 1, 1) && s.At(t + 1) - *before < step_units) continue;
    return t - 0.5;
  }
  return std::nullopt;
}

/// The median (upper middle) of `values`, reordered; 0 when there are fewer than `min_count`.
double MedianOf(std::vector<uint16_t>& values, size_t min_count) {
  if (values.size() < std::max<size_t>(min_count, 1)) return 0;
  auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

/// Median of the valid depths (units) in a disc around `centre` (depth-image coordinates).
double MedianDepthAround(const cv::Mat& depth, cv::Point2d centre, double radius_px) {
  const int rad = std::max(1, static_cast<int>(std::ceil(radius_px)));
  const int c0 = static_cast<int>(std::lround(centre.x)), r0 = static_cast<int>(std::lround(centre.y));
  std::vector<uint16_t> values;
  values.reserve(static_cast<size_t>((2 * rad + 1) * (2 * rad + 1)));
  for (int r = std::max(0, r0 - rad); r <= std::min(depth.rows - 1, r0 + rad); ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    for (int c = std::max(0, c0 - rad); c <= std::min(depth.cols - 1, c0 + rad); ++c) {
      if (d[c] && (c - c0) * (c - c0) + (r - r0) * (r - r0) <= rad * rad) values.push_back(d[c]);
    }
  }
  return MedianOf(values, 1);
}

// Readings farther than this from the centre's median are not the palm (the body behind, a
// flying pixel), metres.
constexpr double kRingBandM = 0.1;

// Median reading of the mask pixels between r_in and r_out (pixels) from `centre` (box
// coordinates) that lie within `band` units of `z_centre`; 0 when fewer than 4 do.
double PalmRingDepth(const cv::Mat& depth, const cv::Mat& mask, cv::Point2d centre, double r_in, double r_out,
                     double z_centre, double band) {
  std::vector<uint16_t> values;
  const int r0 = std::max(0, static_cast<int>(std::floor(centre.y - r_out)));
  const int r1 = std::min(depth.rows - 1, static_cast<int>(std::ceil(centre.y + r_out)));
  const int c0 = std::max(0, static_cast<int>(std::floor(centre.x - r_out)));
  const int c1 = std::min(depth.cols - 1, static_cast<int>(std::ceil(centre.x + r_out)));
  for (int r = r0; r <= r1; ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const uint8_t* m = mask.ptr<uint8_t>(r);
    const double dy = r - centre.y;
    for (int c = c0; c <= c1; ++c) {
      if (!m[c] || !d[c] || std::abs(d[c] - z_centre) > band) continue;
      const double dx = c - centre.x, q = dx * dx + dy * dy;
      if (q >= r_in * r_in && q <= r_out * r_out) values.push_back(d[c]);
    }
  }
  return MedianOf(values, 4);
}

}  // namespace

namespace internal {

// The palm radius r is first bracketed by the city-block transform (8-bit, about a quarter of the
// cost of the exact one, the costliest step of a hand): pixel by pixel D2 <= D1 <= sqrt(2) D2, so
// max D1 / sqrt(2) <= r <= max D1, and the kernel never decreases with r, so where it is the same
// at both ends it is the kernel (a far hand: r below 12.5 px gives 3 at both; a near one: 5 at
// both). Only in between is the exact transform taken: the kernel is always the one r gives.
int ClosingKernelFor(const cv::Mat& raw, int kernel_px) {
  const auto kernel = [&](double r) { return std::min(kernel_px, std::max(3, (static_cast<int>(0.4 * r) - 1) | 1)); };
  if (std::min(raw.rows, raw.cols) < 2 * 255) {  // 8-bit L1 distances are exact (see below)
    cv::Mat l1;
    cv::distanceTransform(raw, l1, cv::DIST_L1, 3, CV_8U);
    double d1 = 0;
    cv::minMaxLoc(l1, nullptr, &d1);
    // The float L2 distances are correctly rounded square roots of whole squared distances, so they
    // never exceed the whole number d1; the lower end keeps a margin for that rounding.
    const int at_most = kernel(d1), at_least = kernel(d1 / std::sqrt(2.0) * (1 - 1e-6));
    if (at_most == at_least) return at_most;
    double r = 0;
    cv::minMaxLoc(DistanceNearMax(raw, l1, 1.0).dist, nullptr, &r);
    return kernel(r);
  }
  double r = 0;
  cv::minMaxLoc(Distance(raw), nullptr, &r);
  return kernel(r);
}

}  // namespace internal

std::string ToString(PalmCenterMethod method) {
  return method == PalmCenterMethod::kErosion ? "erosion" : "dt";
}

std::optional<PalmCenterMethod> PalmCenterMethodFromString(std::string_view name) {
  if (name == "dt") return PalmCenterMethod::kDistanceTransform;
  if (name == "erosion") return PalmCenterMethod::kErosion;
  return std::nullopt;
}

std::vector<std::string> HandShapeParams::Validate() const {
  std::vector<std::string> errors;
  if (closing_kernel_px < 0 || closing_kernel_px > 31 || (closing_kernel_px > 0 && closing_kernel_px % 2 == 0)) {
    errors.push_back("closing_kernel_px must be 0 or odd in 1..31 (got " + std::to_string(closing_kernel_px) + ")");
  }
  if (!(min_chain_fraction >= 0 && min_chain_fraction <= 1)) {
    errors.push_back("min_chain_fraction must be in [0, 1] (got " + std::to_string(min_chain_fraction) + ")");
  }
  if (min_blob_area_px < 0) errors.push_back("min_blob_area_px must be >= 0 (got " + std::to_string(min_blob_area_px) + ")");
  if (!(erosion_stop_fraction > 0 && erosion_stop_fraction < 1)) {
    errors.push_back("erosion_stop_fraction must be in (0, 1) (got " + std::to_string(erosion_stop_fraction) + ")");
  }
  if (!(wrist_cut_palm_radii >= 0.5 && wrist_cut_palm_radii <= 4)) {
    errors.push_back("wrist_cut_palm_radii must be in [0.5, 4] (got " + std::to_string(wrist_cut_palm_radii) + ")");
  }
  if (!(dt_plateau_fraction > 0 && dt_plateau_fraction <= 1)) {
    errors.push_back("dt_plateau_fraction must be in (0, 1] (got " + std::to_string(dt_plateau_fraction) + ")");
  }
  if (!(palm_depth_offset_m >= 0 && palm_depth_offset_m <= 0.1)) {
    errors.push_back("palm_depth_offset_m must be in [0, 0.1] (got " + std::to_string(palm_depth_offset_m) + ")");
  }
  if (!(palm_surface_ring_from >= 0 && palm_surface_ring_from < 1)) {
    errors.push_back("palm_surface_ring_from must be in [0, 1) (got " + std::to_string(palm_surface_ring_from) + ")");
  }
  if (!(palm_center_from_wrist_palm_radii >= 0 && palm_center_from_wrist_palm_radii <= 4)) {
    errors.push_back("palm_center_from_wrist_palm_radii must be in [0, 4] (got " +
                     std::to_string(palm_center_from_wrist_palm_radii) + ")");
  }
  if (!(wrist_narrowing_fraction >= 0 && wrist_narrowing_fraction < 1)) {
    errors.push_back("wrist_narrowing_fraction must be in [0, 1) (got " + std::to_string(wrist_narrowing_fraction) + ")");
  }
  if (!(wrist_cut_max_palm_radii >= 0.5 && wrist_cut_max_palm_radii <= 4)) {
    errors.push_back("wrist_cut_max_palm_radii must be in [0.5, 4] (got " +
                     std::to_string(wrist_cut_max_palm_radii) + ")");
  }
  if (!(palm_center_wrist_shift_palm_radii >= 0 && palm_center_wrist_shift_palm_radii <= 1)) {
    errors.push_back("palm_center_wrist_shift_palm_radii must be in [0, 1] (got " +
                     std::to_string(palm_center_wrist_shift_palm_radii) + ")");
  }
  internal::Range(errors, "wrist_crease_m", wrist_crease_m, 0, 0.05);
  internal::Range(errors, "wrist_crease_before_palm_radii", wrist_crease_before_palm_radii, 0, 2);
  internal::Range(errors, "wrist_crease_beyond_palm_radii", wrist_crease_beyond_palm_radii, 0, 2);
  internal::Range(errors, "wrist_step_m", wrist_step_m, 0, 0.2);
  internal::Range(errors, "wrist_step_max_removed_palm_radii", wrist_step_max_removed_palm_radii, 0, 4);
  internal::Range(errors, "wrist_step_from_palm_radii", wrist_step_from_palm_radii, 0, 4);
  if (!(min_forearm_palm_radii >= 0)) {
    errors.push_back("min_forearm_palm_radii must be >= 0 (got " + std::to_string(min_forearm_palm_radii) + ")");
  }
  if (!(min_forearm_palm_radii_unhinted >= 0)) {
    errors.push_back("min_forearm_palm_radii_unhinted must be >= 0 (got " +
                     std::to_string(min_forearm_palm_radii_unhinted) + ")");
  }
  return errors;
}

cv::Mat CleanHandMask(const cv::Mat& mask, const HandShapeParams& params) {
  internal::RequireType(mask, CV_8UC1, "CleanHandMask", "mask");
  ThrowIfInvalid(params.Validate(), "CleanHandMask: invalid HandShapeParams");
  const cv::Mat clean = CleanPadded(PaddedBinary(mask), params);
  return clean(cv::Rect(kPad, kPad, mask.cols, mask.rows)).clone();
}

PalmCenter PalmCenterByDistanceTransform(const cv::Mat& mask, double plateau_fraction) {
  internal::RequireType(mask, CV_8UC1, "PalmCenterByDistanceTransform", "mask");
  if (!(plateau_fraction > 0 && plateau_fraction <= 1)) {
    throw InvalidArgument("PalmCenterByDistanceTransform: plateau_fraction must be in (0, 1] (got " +
                          std::to_string(plateau_fraction) + ")");
  }
  return Unpad(MaxOfDistance(Distance(PaddedBinary(mask)), plateau_fraction));
}

PalmCenter PalmCenterByErosion(const cv::Mat& mask, double stop_fraction) {
  internal::RequireType(mask, CV_8UC1, "PalmCenterByErosion", "mask");
  if (!(stop_fraction > 0 && stop_fraction < 1)) {
    throw InvalidArgument("PalmCenterByErosion: stop_fraction must be in (0, 1) (got " + std::to_string(stop_fraction) + ")");
  }
  const cv::Mat padded = PaddedBinary(mask);
  return Unpad(ErosionCenterPadded(padded, Distance(padded), stop_fraction));
}

namespace {

// DescribeHand; without `outline` the contour and its wrist ends are left out (internal::DescribePalm).
std::optional<HandObservation> DescribeOne(const cv::Mat& mask, const cv::Rect& bbox_px, const HandDepth& depth,
                                           const HandShapeParams& params, std::optional<cv::Point2d> arm_hint_px,
                                           bool outline) {
  internal::RequireType(mask, CV_8UC1, "DescribeHand", "mask");
  ThrowIfInvalid(params.Validate(), "DescribeHand: invalid HandShapeParams");
  if (bbox_px.size() != mask.size()) {
    throw InvalidArgument("DescribeHand: bbox_px must have the mask's size " + internal::SizeString(mask.size()) +
                          " (got " + internal::SizeString(bbox_px.size()) + ")");
  }
  const bool has_depth = !depth.depth.empty();
  if (has_depth) {
    internal::RequireType(depth.depth, CV_16UC1, "DescribeHand", "depth.depth");
    const cv::Rect frame(0, 0, depth.depth.cols, depth.depth.rows);
    if ((bbox_px & frame) != bbox_px) {
      throw InvalidArgument("DescribeHand: bbox_px lies outside the depth image " +
                            internal::SizeString(depth.depth.size()));
    }
  }
  const bool metric = has_depth && depth.depth_unit_m > 0;
  if (metric && (depth.intrinsics.width != depth.depth.cols || depth.intrinsics.height != depth.depth.rows)) {
    throw InvalidArgument("DescribeHand: depth.intrinsics are for " +
                          internal::SizeString({depth.intrinsics.width, depth.intrinsics.height}) +
                          " but the depth image is " + internal::SizeString(depth.depth.size()));
  }

  // Work in padded ROI coordinates: p_roi = p_padded - kPad; p_image = p_roi + bbox.tl().
  const cv::Point2d to_image(bbox_px.x - kPad, bbox_px.y - kPad);
  // The closing must not bridge the gaps between the fingers of a small (far) hand: its kernel is
  // at most 0.4 palm radii (palm radius of the raw region), and at least 3 pixels.
  const cv::Mat raw = PaddedBinary(mask);
  HandShapeParams clean_params = params;
  if (params.closing_kernel_px > 3) clean_params.closing_kernel_px = internal::ClosingKernelFor(raw, params.closing_kernel_px);
  cv::Mat work = CleanPadded(raw, clean_params);
  // The exact distances only where the maximum and its plateau can be (DistanceNearMax), from the
  // city-block transform, which the erosion centre below needs anyway.
  const bool small = std::min(work.rows, work.cols) < 2 * 255;
  cv::Mat l1 = CityBlock(work);
  const auto Exact = [&](std::initializer_list<cv::Point> keep) {
    return small ? DistanceNearMax(work, l1, params.dt_plateau_fraction, keep)
                 : internal::NearMaxDistance{Distance(work), cv::Rect(0, 0, work.cols, work.rows)};
  };
  internal::NearMaxDistance dist = Exact({});
  PalmCenter dt = MaxOfDistance(dist, params.dt_plateau_fraction);
  if (!dt.found) return std::nullopt;

  // Hand axis: principal axis of the mask (image moments).
  const cv::Moments mo = cv::moments(work, true);
  const double theta = 0.5 * std::atan2(2 * mo.mu11, mo.mu20 - mo.mu02);
  cv::Point2d axis(std::cos(theta), std::sin(theta));

  // Forearm side: a given hint; for a crop (no depth frame), where the mask touches the crop's
  // border (the arm enters a crop from its border; in a full depth frame a border touch is as
  // likely to be fingers leaving the image); else from the shape (see below).
  std::optional<cv::Point2d> hint;
  if (arm_hint_px) hint = *arm_hint_px - to_image;
  if (!hint) {
    const int min_touch = std::max(3, static_cast<int>(std::lround(0.5 * dt.radius_px)));
    if (!has_depth) {
      hint = BorderTouch(work, min_touch);
    }
  }
  cv::Point2d forearm = axis;
  {
    // Extents of the mask along +-axis from the palm centre.
    double max_plus = 0, max_minus = 0;
    for (int r = 0; r < work.rows; ++r) {
      const uint8_t* w = work.ptr<uint8_t>(r);
      for (int c = 0; c < work.cols; ++c) {
        if (!w[c]) continue;
        const double t = Dot(cv::Point2d(c, r) - dt.px, axis);
        max_plus = std::max(max_plus, t);
        max_minus = std::max(max_minus, -t);
      }
    }
    if (hint) {
      if (Dot(*hint - dt.px, axis) < 0) forearm = -axis;
    } else {
      // The arm end is cut flat (by the region's edge or a wrist cut): its cap, the mask within a
      // thin slab at the extremity, is one run about as wide as a wrist. A finger end's cap is a
      // narrow rounded tip, or several tips. One arm-like end decides; else the end reaching
      // farther is the arm (it goes on).
      const std::optional<cv::Point2d> fingers = FingerSide(work, dt);
      const bool plus_arm = ArmLikeEnd(work, dt, axis, max_plus);
      const bool minus_arm = ArmLikeEnd(work, dt, -axis, max_minus);
      if (fingers) {
        forearm = Dot(*fingers, axis) > 0 ? -axis : axis;
      } else if (minus_arm && !plus_arm) {
        forearm = -axis;
      } else if (plus_arm && !minus_arm) {
        forearm = axis;
      } else if (max_minus > max_plus) {
        forearm = -axis;
      }
    }
  }

  // Wrist cut: remove everything beyond the line at wrist_cut_palm_radii palm radii, or farther
  // out where the mask narrows to a wrist (WristNarrowing).
  double cut_t = params.wrist_cut_palm_radii * dt.radius_px;
  double extent = 0;  // how far the mask reaches on the forearm side
  if (params.wrist_narrowing_fraction > 0) {
    const Narrowing n = WristNarrowing(work, dt, forearm, params.wrist_narrowing_fraction, params.wrist_cut_max_palm_radii);
    extent = n.extent_px;
    cut_t = std::max(cut_t, n.cut_t);
  } else {
    extent = MaskExtent(work, dt.px, forearm);
  }
  const cv::Point2d first_centre = dt.px;  // the frame of cut_t and wrist_t
  const double beyond = extent - cut_t;
  HandObservation hand;
  hand.wrist_found = false;
  double wrist_t = extent;  // the wrist line: where the mask ends on the forearm side, or the cut
  const double min_forearm = hint ? params.min_forearm_palm_radii : params.min_forearm_palm_radii_unhinted;
  bool cut = params.cut_wrist && beyond > min_forearm * dt.radius_px;
  if (cut && params.wrist_crease_m > 0 && metric) {
    cut_t = WristCrease(work, depth.depth, to_image, dt, forearm, cut_t, extent, params.wrist_crease_before_palm_radii,
                        params.wrist_crease_beyond_palm_radii, params.wrist_crease_m / depth.depth_unit_m);
  } else if (!cut && params.cut_wrist && !hint && params.wrist_step_m > 0 && metric) {
    if (const auto step = WristStep(work, depth.depth, to_image, dt, forearm, extent, params.wrist_step_from_palm_radii,
                                    params.wrist_step_max_removed_palm_radii, params.wrist_step_m / depth.depth_unit_m)) {
      cut_t = *step;
      cut = true;
    }
  }
  if (cut) {
    hand.wrist_found = true;
    wrist_t = cut_t;
    for (int r = 0; r < work.rows; ++r) {
      uint8_t* w = work.ptr<uint8_t>(r);
      for (int c = 0; c < work.cols; ++c) {
        if (w[c] && Dot(cv::Point2d(c, r) - dt.px, forearm) > cut_t) w[c] = 0;
      }
    }
    // Keep the piece holding the palm centre (a cut can leave a separate stub).
    cv::Mat labels;
    cv::connectedComponents(work, labels, 8, CV_32S);
    const int keep = labels.at<int>(cv::Point(static_cast<int>(dt.px.x), static_cast<int>(dt.px.y)));
    if (keep > 0) cv::compare(labels, keep, work, cv::CMP_EQ);
    l1 = CityBlock(work);
  }
  // (The palm-only description needs the erosion centre only when it is the centre used: as an
  // extra exact pixel it changes no distance of the maximum's plateau.)
  const bool need_erosion = outline || params.palm_center == PalmCenterMethod::kErosion;
  auto [erosion, erosion_pixel] =
      need_erosion ? ErosionCenterOfL1(l1, params.erosion_stop_fraction) : std::pair<PalmCenter, cv::Point>{};
  if (hand.wrist_found) {
    dist = erosion.found ? Exact({erosion_pixel}) : Exact({});
    const PalmCenter again = MaxOfDistance(dist, params.dt_plateau_fraction);
    if (again.found) dt = again;
  } else if (erosion.found && dist.At(erosion_pixel) == 0) {
    dist = Exact({erosion_pixel});  // the erosion centre is no candidate of the maximum (0 = not computed)
  }
  if (erosion.found) erosion.radius_px = dist.At(erosion_pixel);
  const PalmCenter& chosen = params.palm_center == PalmCenterMethod::kErosion && erosion.found ? erosion : dt;

  // Tight box of what is left.
  const cv::Rect tight = cv::boundingRect(work);
  if (tight.empty()) return std::nullopt;
  hand.bbox_px = cv::Rect(tight.x + static_cast<int>(to_image.x), tight.y + static_cast<int>(to_image.y), tight.width,
                          tight.height);
  hand.mask = work(tight).clone();
  hand.area_px = cv::countNonZero(hand.mask);
  hand.palm_center_dt_px = dt.px + to_image;
  hand.palm_center_erosion_px = (erosion.found ? erosion.px : dt.px) + to_image;
  hand.palm_center_px = chosen.px + to_image;
  hand.palm_radius_px = chosen.radius_px;
  // Move the centre along the axis, towards the wrist: to palm_center_from_wrist_palm_radii from
  // the wrist line when there is one, else by palm_center_wrist_shift_palm_radii; it stays inside
  // the mask.
  double shift = params.palm_center_wrist_shift_palm_radii * chosen.radius_px;
  if (hand.wrist_found && params.palm_center_from_wrist_palm_radii > 0) {
    shift = wrist_t - params.palm_center_from_wrist_palm_radii * chosen.radius_px - Dot(chosen.px - first_centre, forearm);
  }
  if (shift != 0) {
    const cv::Point2d shifted = chosen.px + forearm * shift;
    const cv::Point sp(static_cast<int>(std::lround(shifted.x)), static_cast<int>(std::lround(shifted.y)));
    if (sp.x >= 0 && sp.y >= 0 && sp.x < work.cols && sp.y < work.rows && work.at<uint8_t>(sp)) {
      hand.palm_center_px = shifted + to_image;
    }
  }
  hand.axis_dir = -forearm;

  // Contour, ordered from wrist end a around the fingers to wrist end b.
  if (outline) {
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(work, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    size_t longest = 0;
    for (size_t i = 1; i < contours.size(); ++i) {
      if (contours[i].size() > contours[longest].size()) longest = i;
    }
    std::vector<cv::Point> contour = std::move(contours[longest]);
    // The wrist ends: the contour points nearest the wrist line on its two sides (perp = axis_dir
    // turned +90 degrees in image coordinates, i.e. to the image-right of a hand pointing up).
    const cv::Point2d perp(-hand.axis_dir.y, hand.axis_dir.x);
    const double band = std::max(1.5, 0.15 * dt.radius_px);
    int ia = -1, ib = -1;
    double best_a = -1e300, best_b = 1e300;
    for (int i = 0; i < static_cast<int>(contour.size()); ++i) {
      const cv::Point2d p = cv::Point2d(contour[i]) - dt.px;
      if (Dot(p, forearm) < wrist_t - band) continue;
      const double s = Dot(p, perp);
      if (s > best_a) {
        best_a = s;
        ia = i;
      }
      if (s < best_b) {
        best_b = s;
        ib = i;
      }
    }
    if (ia < 0) ia = ib = 0;
    // Rotate so that the contour starts at a, and orient it so that the walk from a reaches b around
    // the fingers (the side away from the wrist), not along the wrist line.
    const int n = static_cast<int>(contour.size());
    std::rotate(contour.begin(), contour.begin() + ia, contour.end());
    ib = (ib - ia + n) % n;
    double forward_wrist = 0;  // mean forearm coordinate of the forward path a -> b
    for (int i = 0; i <= ib; ++i) forward_wrist += Dot(cv::Point2d(contour[i]) - dt.px, forearm);
    forward_wrist /= (ib + 1);
    double backward_wrist = 0;
    for (int i = ib; i <= n; ++i) backward_wrist += Dot(cv::Point2d(contour[i % n]) - dt.px, forearm);
    backward_wrist /= (n - ib + 1);
    if (ib > 0 && forward_wrist > backward_wrist) {
      std::reverse(contour.begin() + 1, contour.end());
      ib = (n - ib) % n;
    }
    hand.wrist_b_index = ib;
    hand.wrist_a_px = cv::Point2d(contour[0]) + to_image;
    hand.wrist_b_px = cv::Point2d(contour[static_cast<size_t>(ib)]) + to_image;
    const cv::Point offset(static_cast<int>(to_image.x), static_cast<int>(to_image.y));
    for (cv::Point& p : contour) p += offset;
    hand.contour = std::move(contour);
  }

  // Depth measures.
  if (has_depth) {
    const cv::Mat roi = depth.depth(hand.bbox_px);
    double sum = 0, area_m2 = 0;
    int valid = 0;
    const double fx = depth.intrinsics.fx, fy = depth.intrinsics.fy;
    for (int r = 0; r < roi.rows; ++r) {
      const uint16_t* d = roi.ptr<uint16_t>(r);
      const uint8_t* m = hand.mask.ptr<uint8_t>(r);
      for (int c = 0; c < roi.cols; ++c) {
        if (!m[c] || !d[c]) continue;
        sum += d[c];
        ++valid;
        if (metric) {
          const double z = d[c] * depth.depth_unit_m;
          area_m2 += z * z / (fx * fy);
        }
      }
    }
    if (valid > 0) {
      hand.mean_depth_units = sum / valid;
      if (metric) {
        hand.metric = true;
        hand.mean_depth_m = hand.mean_depth_units * depth.depth_unit_m;
        // Pixels without depth count at the mean depth.
        const double z = hand.mean_depth_m;
        hand.area_m2 = area_m2 + (hand.area_px - valid) * z * z / (fx * fy);
        double z_palm = MedianDepthAround(depth.depth, hand.palm_center_px, 0.5 * hand.palm_radius_px) * depth.depth_unit_m;
        if (z_palm <= 0) z_palm = hand.mean_depth_m;
        double z_surface = z_palm;
        if (params.palm_surface_ring_from > 0) {
          const double ring = PalmRingDepth(roi, hand.mask, hand.palm_center_px - cv::Point2d(hand.bbox_px.tl()),
                                            params.palm_surface_ring_from * hand.palm_radius_px,
                                            hand.palm_radius_px, z_palm / depth.depth_unit_m,
                                            kRingBandM / depth.depth_unit_m) *
                              depth.depth_unit_m;
          z_surface = std::max(z_surface, ring);
        }
        const cv::Point3d surface = BackProject(depth.intrinsics, hand.palm_center_px.x, hand.palm_center_px.y, z_surface);
        hand.palm_center_m = surface * (1.0 + params.palm_depth_offset_m / cv::norm(surface));
        hand.palm_radius_m = hand.palm_radius_px * z_palm / fx;
      }
    }
  }
  return hand;
}

}  // namespace

std::optional<HandObservation> DescribeHand(const cv::Mat& mask, const cv::Rect& bbox_px, const HandDepth& depth,
                                            const HandShapeParams& params, std::optional<cv::Point2d> arm_hint_px) {
  return DescribeOne(mask, bbox_px, depth, params, arm_hint_px, true);
}

namespace internal {

std::optional<HandObservation> DescribePalm(const cv::Mat& mask, const cv::Rect& bbox_px, const HandDepth& depth,
                                            const HandShapeParams& params, std::optional<cv::Point2d> arm_hint_px) {
  return DescribeOne(mask, bbox_px, depth, params, arm_hint_px, false);
}

}  // namespace internal

}  // namespace rgbdhand
