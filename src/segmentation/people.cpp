// People as grown depth layers (the surveillance thesis): floor/ceiling planes removed (RANSAC),
// histogram of valid depths, smoothed, peaks, a region grown from each peak's densest point,
// person-sized layers kept; smaller layers in front of a person (a hand cut off from its arm by a
// depth jump) are attached to it.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "internal/components.h"
#include "internal/byte_scan.h"
#include "internal/kernels.h"
#include "seg_internal.h"

namespace rgbdhand::internal {
namespace {

struct Part {
  int label = 0;  // value in the flood mask
  cv::Rect bbox;
  int area = 0;
  double p05 = 0, p50 = 0, p95 = 0;  // depth percentiles, units
  bool measured = false;  // p05, p50, p95 set
  std::vector<int> hist;  // pixels per depth value, from depth hist_lo (for merging without a rescan)
  int hist_lo = 0;
  bool person = false;
  bool wall = false;  // flat or wider/taller than a person: never a person, not even as a fallback
  int attach_to = -1;  // index of the part it joins
};

// Marks points of near-horizontal planes as unavailable (avail = 0). Metric depth only.
// The sampled points are kept as three float arrays (structure of arrays), and a hypothesis stops
// counting as soon as it can no longer beat the best one (the result is the same as a full count).
void RemovePlanes(const cv::Mat& depth, const DepthScale& s, const PlaneRemovalParams& p, cv::Mat& avail) {
  std::vector<float> xs, ys, zs;
  const size_t cap = size_t(depth.rows / p.sample_step_px + 1) * size_t(depth.cols / p.sample_step_px + 1);
  xs.reserve(cap);
  ys.reserve(cap);
  zs.reserve(cap);
  for (int r = 0; r < depth.rows; r += p.sample_step_px) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const uint8_t* a = avail.ptr<uint8_t>(r);
    for (int c = 0; c < depth.cols; c += p.sample_step_px) {
      if (!a[c]) continue;
      const double z = d[c] * s.unit_m;
      xs.push_back(float(z * (c - s.k.cx) / s.k.fx));
      ys.push_back(float(z * (r - s.k.cy) / s.k.fy));
      zs.push_back(float(z));
    }
  }
  if (xs.size() < 50) return;
  const double min_ny = std::cos(p.max_tilt_deg * CV_PI / 180.0);
  const size_t needed = size_t(std::ceil(p.min_inlier_fraction * double(xs.size())));
  cv::RNG rng(0x5E6D);  // fixed seed: deterministic
  std::vector<cv::Vec4d> planes;
  constexpr size_t kChunk = 512;
  for (int plane = 0; plane < p.max_planes && xs.size() >= 3; ++plane) {
    cv::Vec4d best;
    size_t best_count = 0;
    const size_t np = xs.size();
    const int n = int(np);
    const float* X = xs.data();
    const float* Y = ys.data();
    const float* Z = zs.data();
    for (int it = 0; it < p.iterations; ++it) {
      const int ia = rng.uniform(0, n), ib = rng.uniform(0, n), ic = rng.uniform(0, n);
      const cv::Point3f a(X[ia], Y[ia], Z[ia]), b(X[ib], Y[ib], Z[ib]), c(X[ic], Y[ic], Z[ic]);
      cv::Vec3d nv = cv::Vec3d(b.x - a.x, b.y - a.y, b.z - a.z).cross(cv::Vec3d(c.x - a.x, c.y - a.y, c.z - a.z));
      const double len = cv::norm(nv);
      if (len < 1e-9) continue;
      nv /= len;
      if (std::abs(nv[1]) < min_ny) continue;
      const double off = -(nv[0] * a.x + nv[1] * a.y + nv[2] * a.z);
      // Inliers counted in float (vectorised; the points are floats already).
      const float n0 = float(nv[0]), n1 = float(nv[1]), n2 = float(nv[2]), fo = float(off), tol = float(p.inlier_m);
      size_t count = 0;
      for (size_t i0 = 0; i0 < np; i0 += kChunk) {
        // Cannot beat the best any more: stop (a hypothesis only wins with more inliers).
        if (count + (np - i0) <= best_count) break;
        const size_t chunk = std::min(np, i0 + kChunk) - i0;
        count += size_t(CountNearPlaneF(X + i0, Y + i0, Z + i0, chunk, n0, n1, n2, fo, tol));
      }
      if (count > best_count) {
        best_count = count;
        best = {nv[0], nv[1], nv[2], off};
      }
    }
    if (best_count < needed || best_count == 0) break;
    planes.push_back(best);
    size_t w = 0;
    for (size_t i = 0; i < np; ++i) {
      if (std::abs(best[0] * X[i] + best[1] * Y[i] + best[2] * Z[i] + best[3]) < p.inlier_m) continue;
      xs[w] = xs[i];
      ys[w] = ys[i];
      zs[w] = zs[i];
      ++w;
    }
    xs.resize(w);
    ys.resize(w);
    zs.resize(w);
  }
  if (planes.empty()) return;
  // Every available pixel: distance = z * (a * xn + b * yn + c) + d, xn per column, yn per row.
  // The distance is computed in float first (eight lanes per vector instead of four, and no
  // int-to-double conversion): a pixel clearly on or clearly off the plane is decided by it, and
  // only a pixel within kBand of the tolerance is decided again in double, so the pixels removed
  // are exactly those of the double test (the float error is below 1e-5 m at 8 m; kBand 1e-4 m).
  std::vector<double> xn(size_t(depth.cols));
  std::vector<float> xnf(size_t(depth.cols));
  for (int c = 0; c < depth.cols; ++c) {
    xn[size_t(c)] = (c - s.k.cx) / s.k.fx;
    xnf[size_t(c)] = float(xn[size_t(c)]);
  }
  constexpr float kBand = 1e-4f;
  // A plane cannot reach a row whose s = a * xn + b * yn + c has the sign of d at both ends of the
  // row: s is linear in the column, so it has that sign all along, and the distance z * s + d is at
  // least |d| for every depth z >= 0. A floor is skipped above the horizon, a ceiling below it. The
  // margin is far beyond the float error and kBand, so a skipped row holds no pixel that either
  // test would remove.
  constexpr double kSkipMargin = 1e-3;
  const double unit = s.unit_m, tol = p.inlier_m;
  const float unit_f = float(unit), tol_lo = float(tol) - kBand, tol_hi = float(tol) + kBand;
  const double* X = xn.data();
  const float* XF = xnf.data();
  const int last = depth.cols - 1;
  std::vector<float> dist(size_t(depth.cols));
  // A pixel is on some plane when its smallest distance to them is below the tolerance: one pass
  // per plane keeps that smallest float distance, and the pixels whose smallest distance falls in
  // the band are decided again in double against every plane.
  for (int r = 0; r < depth.rows; ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const double yn = (r - s.k.cy) / s.k.fy;
    float* ds = dist.data();
    int reaching = 0;
    for (const cv::Vec4d& pl : planes) {
      const double row_term = pl[1] * yn + pl[2];
      const double s0 = pl[0] * X[0] + row_term, s1 = pl[0] * X[last] + row_term;
      if (std::abs(pl[3]) >= tol + kSkipMargin && s0 * pl[3] > 0 && s1 * pl[3] > 0) continue;
      PlaneRowDistance(d, XF, depth.cols, unit_f, float(pl[0]), float(row_term), float(pl[3]), reaching == 0, ds);
      ++reaching;
    }
    if (reaching == 0) continue;
    uint8_t* a = avail.ptr<uint8_t>(r);
    if (ClearBelowCountBand(ds, depth.cols, tol_lo, tol_hi, a) == 0) continue;
    for (int c = 0; c < depth.cols; ++c) {
      if (!(ds[c] >= tol_lo && ds[c] < tol_hi)) continue;
      const double z = d[c] * unit;
      for (const auto& pl : planes) {
        const double row_term = pl[1] * yn + pl[2];
        if (std::abs(z * (pl[0] * X[c] + row_term) + pl[3]) < tol) a[c] = 0;
      }
    }
  }
}

// A part's 5th, 50th and 95th depth percentiles from its histogram (the same order statistics
// nth_element would give).
void SetPercentiles(Part& part) {
  size_t count = 0;
  for (int n : part.hist) count += size_t(n);
  if (count == 0) return;
  const auto pct = [&](double q) {
    const size_t k = std::min(count - 1, size_t(q * double(count)));  // 0-based rank
    size_t seen = 0;
    for (size_t i = 0; i < part.hist.size(); ++i) {
      seen += size_t(part.hist[i]);
      if (seen > k) return double(part.hist_lo + int(i));
    }
    return double(part.hist_lo + int(part.hist.size()) - 1);
  };
  part.p05 = pct(0.05);
  part.p50 = pct(0.5);
  part.p95 = pct(0.95);
}

// b's pixels join a: a's histogram becomes the sum of both (no pass over the merged pixels).
void MergeHistogram(Part& a, const Part& b) {
  if (b.hist.empty()) return;
  if (a.hist.empty()) {
    a.hist = b.hist;
    a.hist_lo = b.hist_lo;
    return;
  }
  const int lo = std::min(a.hist_lo, b.hist_lo);
  const int hi = std::max(a.hist_lo + int(a.hist.size()), b.hist_lo + int(b.hist.size()));
  std::vector<int> sum(size_t(hi - lo), 0);
  for (size_t i = 0; i < a.hist.size(); ++i) sum[size_t(a.hist_lo - lo) + i] += a.hist[i];
  for (size_t i = 0; i < b.hist.size(); ++i) sum[size_t(b.hist_lo - lo) + i] += b.hist[i];
  a.hist = std::move(sum);
  a.hist_lo = lo;
}

// One person made of every pixel of `mask` (no people split, or a scene without person-sized layers).
void WholeLayer(const cv::Mat& depth, const DepthScale& s, const cv::Mat& mask, PeopleResult& result) {
  Person p;
  p.id = 1;
  p.bbox_px = cv::boundingRect(mask);
  if (p.bbox_px.empty()) return;
  p.mask = mask(p.bbox_px).clone();
  p.area_px = cv::countNonZero(p.mask);
  std::vector<uint16_t> ds;
  ds.reserve(size_t(p.area_px));
  for (int r = p.bbox_px.y; r < p.bbox_px.br().y; ++r)
    for (int c = p.bbox_px.x; c < p.bbox_px.br().x; ++c)
      if (mask.at<uint8_t>(r, c)) ds.push_back(depth.at<uint16_t>(r, c));
  std::nth_element(ds.begin(), ds.begin() + std::ptrdiff_t(ds.size() / 2), ds.end());
  p.depth_units = ds[ds.size() / 2];
  p.depth_m = s.metric ? p.depth_units * s.unit_m : kNaN;
  p.full_size = false;
  result.labels.setTo(1, mask);
  result.people.push_back(std::move(p));
}

}  // namespace

PeopleResult FindPeople(const cv::Mat& depth, const DepthScale& s, const SegmentationParams& params) {
  const PersonParams& pp = params.people;
  PeopleResult result;
  result.labels = cv::Mat(depth.size(), CV_8UC1, cv::Scalar(0));
  // Available pixels: valid depth in range.
  double lo_units = 1, hi_units = 65535;
  if (s.metric) {
    lo_units = std::max(1.0, pp.min_depth_m / s.unit_m);
    hi_units = std::min(65535.0, pp.max_depth_m / s.unit_m);
  }
  cv::Mat avail;
  cv::inRange(depth, cv::Scalar(lo_units), cv::Scalar(hi_units), avail);
  if (cv::countNonZero(avail) == 0) return result;
  if (s.metric && params.planes.enabled && params.planes.max_planes > 0) RemovePlanes(depth, s, params.planes, avail);

  if (!params.find_people) {
    WholeLayer(depth, s, avail, result);
    return result;
  }

  // Histogram of the available depths.
  const double bw = s.metric ? pp.bin_width_m / s.unit_m : pp.bin_width_units;
  const int nbins = int((hi_units - lo_units) / bw) + 1;
  std::vector<double> hist(size_t(nbins), 0.0);
  // Per depth value: its histogram bin, and its layer bin (lo + b * bw <= d < lo + (b + 1) * bw,
  // the same comparisons the layer test of a peak makes), so no pixel divides.
  const int max_d = int(std::min(65535.0, std::floor(hi_units)));
  std::vector<int> hist_bin(size_t(max_d) + 1, 0), layer_bin(size_t(max_d) + 1, -2);
  for (int d = 0; d <= max_d; ++d) {
    if (d < lo_units) continue;
    hist_bin[size_t(d)] = std::min(nbins - 1, int((d - lo_units) / bw));
    int b = int((d - lo_units) / bw);
    while (b > 0 && lo_units + b * bw > d) --b;
    while (lo_units + (b + 1) * bw <= d) ++b;
    layer_bin[size_t(d)] = b;
  }
  // Region growing from each peak's densest point. The flood mask holds 1 = blocked (unavailable),
  // k >= 2 = grown part k; floodFill never enters a non-zero mask pixel.
  cv::Mat flood(depth.rows + 2, depth.cols + 2, CV_8UC1);
  flood.row(0).setTo(1);
  flood.row(flood.rows - 1).setTo(1);
  flood.col(0).setTo(1);
  flood.col(flood.cols - 1).setTo(1);
  cv::Mat inner = flood(cv::Rect(1, 1, depth.cols, depth.rows));
  cv::threshold(avail, inner, 0, 1, cv::THRESH_BINARY_INV);  // 0 where available, else 1 (one pass)
  const int cell = pp.density_cell_px;
  const int gr = (depth.rows + cell - 1) / cell, gc = (depth.cols + cell - 1) / cell;
  std::vector<int> density(size_t(gr) * size_t(gc));
  // Pixels per (density cell, layer bin) of what is not grown yet: a peak's density map is the sum
  // of three layer bins per cell, and a grown part's pixels are taken off (instead of a full-frame
  // pass per peak). Layer bins -1..nbins are stored at +1, the bins of a cell side by side (pixels
  // of one cell have similar depths, so the counts they touch are near each other in memory); used
  // when the table stays small.
  const int nlb = nbins + 2;
  const size_t ncell = size_t(gr) * size_t(gc);
  const bool cell_table = size_t(nlb) * ncell <= (size_t(1) << 22);
  // A count is at most cell * cell (<= 64 * 64, PersonParams::Validate): 16 bits hold it, and the table
  // (zeroed every frame) is half the size.
  std::vector<uint16_t> cell_hist;
  // Cell of each column and of each row (no division per pixel).
  std::vector<int> col_cell(size_t(depth.cols)), row_cell_base(size_t(depth.rows));
  for (int c = 0; c < depth.cols; ++c) col_cell[size_t(c)] = c / cell;
  // Offset of each column's cell within a row of cells of the cell table.
  std::vector<size_t> col_off(size_t(depth.cols));
  for (int c = 0; c < depth.cols; ++c) col_off[size_t(c)] = size_t(col_cell[size_t(c)]) * size_t(nlb);
  for (int r = 0; r < depth.rows; ++r) row_cell_base[size_t(r)] = (r / cell) * gc;
  // Layer index (layer bin + 1, or -1) of every available depth value: one lookup per pixel.
  // (An available pixel's depth lies in [lo_units, max_d]: inRange above.)
  std::vector<int16_t> layer_of(size_t(max_d) + 1, -1);
  for (int d = 0; d <= max_d; ++d) {
    const int b = layer_bin[size_t(d)];
    layer_of[size_t(d)] = int16_t(b < -1 || b > nbins ? -1 : b + 1);
  }
  // One pass over the available pixels: the depth histogram and the cell table.
  // Pixels per depth value, binned into the histogram afterwards (one lookup less per pixel).
  std::vector<int> value_count(size_t(max_d) + 1, 0);
  if (cell_table) cell_hist.assign(size_t(nlb) * ncell, 0);
  for (int r = 0; r < depth.rows; ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const uint8_t* a = avail.ptr<uint8_t>(r);
    uint16_t* base = cell_table ? cell_hist.data() + size_t(row_cell_base[size_t(r)]) * size_t(nlb) : nullptr;
    ForEachNonZero(a, 0, depth.cols, [&](int c) {
      ++value_count[d[c]];
      if (!base) return;
      const int li = layer_of[d[c]];
      if (li >= 0) ++base[col_off[size_t(c)] + size_t(li)];
    });
  }
  // Whole numbers, so the sums are exact in any order.
  for (int v = 0; v <= max_d; ++v) hist[size_t(hist_bin[size_t(v)])] += value_count[size_t(v)];
  std::vector<double> smooth(hist.size(), 0.0);
  for (int i = 0; i < nbins; ++i) {
    double sum = 0;
    for (int j = std::max(0, i - pp.smooth_radius_bins); j <= std::min(nbins - 1, i + pp.smooth_radius_bins); ++j)
      sum += hist[size_t(j)];
    smooth[size_t(i)] = sum / (2 * pp.smooth_radius_bins + 1);
  }
  std::vector<int> peaks;
  for (int i = 0; i < nbins; ++i) {
    const double left = i > 0 ? smooth[size_t(i - 1)] : 0.0;
    const double right = i + 1 < nbins ? smooth[size_t(i + 1)] : 0.0;
    // A bin exceeding both neighbours; plateaus count once (strict on the left).
    if (smooth[size_t(i)] > left && smooth[size_t(i)] >= right && hist[size_t(i)] >= pp.min_peak_px) peaks.push_back(i);
  }
  std::stable_sort(peaks.begin(), peaks.end(), [&](int a, int b) { return smooth[size_t(a)] > smooth[size_t(b)]; });
  if (int(peaks.size()) > pp.max_peaks) peaks.resize(size_t(pp.max_peaks));

  cv::Mat depth_f;
  depth.convertTo(depth_f, CV_32F);
  const double step = s.metric ? pp.grow_step_m / s.unit_m : pp.grow_step_units;
  // Depth percentiles of a part by counting (the same order statistics nth_element would give).
  std::vector<int> depth_count(size_t(max_d) + 1, 0);  // a part's pixels are available: depth <= max_d
  // Visits the pixels of part `label` within `box` once: takes them off the cell table (when
  // `take_off`) and measures the part's depth percentiles. False when the part has no pixel.
  const auto account = [&](Part& part, bool take_off) {
    size_t count = 0;
    int dmin = 65535, dmax = 0;
    take_off = take_off && cell_table;
    // Locals, not part.bbox: the counts written below could alias it for the compiler.
    const int x0 = part.bbox.x, x1 = part.bbox.br().x, y0 = part.bbox.y, y1 = part.bbox.br().y;
    const auto label = uint8_t(part.label);
    int* count_of = depth_count.data();
    for (int r = y0; r < y1; ++r) {
      const uint8_t* m = inner.ptr<uint8_t>(r);
      const uint16_t* d = depth.ptr<uint16_t>(r);
      uint16_t* base = take_off ? cell_hist.data() + size_t(row_cell_base[size_t(r)]) * size_t(nlb) : nullptr;
      ForEachEqual(m, x0, x1, label, [&](int c) {
        const int v = d[c];
        ++count_of[v];
        ++count;
        dmin = std::min(dmin, v);
        dmax = std::max(dmax, v);
        if (!base) return;
        const int li = layer_of[size_t(v)];
        if (li >= 0) --base[col_off[size_t(c)] + size_t(li)];
      });
    }
    if (count == 0) return false;
    part.hist.assign(depth_count.begin() + dmin, depth_count.begin() + dmax + 1);
    part.hist_lo = dmin;
    SetPercentiles(part);
    std::fill(depth_count.begin() + dmin, depth_count.begin() + dmax + 1, 0);
    return true;
  };
  std::vector<Part> parts;
  int next_label = 2;
  // A peak's layer may hold several objects at one depth (two people side by side): after each
  // growing the same layer is searched again until what is left of it is smaller than a peak.
  std::vector<int> queue;
  for (int peak : peaks)
    for (int rep = 0; rep < 4; ++rep) queue.push_back(peak);
  int last_peak = -1;
  bool layer_done = false;
  for (int peak : queue) {
    if (next_label > 254) break;
    if (peak == last_peak && layer_done) continue;
    if (peak != last_peak) layer_done = false;
    last_peak = peak;
    const double dlo = lo_units + (peak - 1) * bw, dhi = lo_units + (peak + 2) * bw;
    std::fill(density.begin(), density.end(), 0);
    if (cell_table) {
      // Layer bins peak - 1 .. peak + 1, stored at peak .. peak + 2.
      const uint16_t* t = cell_hist.data() + size_t(peak);
      for (size_t i = 0; i < ncell; ++i, t += nlb) density[i] = t[0] + t[1] + t[2];
    } else {
      for (int r = 0; r < depth.rows; ++r) {
        const uint16_t* d = depth.ptr<uint16_t>(r);
        const uint8_t* m = inner.ptr<uint8_t>(r);
        int* drow = density.data() + row_cell_base[size_t(r)];
        for (int c = 0; c < depth.cols; ++c)
          if (!m[c] && d[c] >= dlo && d[c] < dhi) ++drow[col_cell[size_t(c)]];
      }
    }
    const auto best = std::max_element(density.begin(), density.end());
    const int64_t left = std::accumulate(density.begin(), density.end(), int64_t(0));
    if (left < pp.min_peak_px || *best < std::max(1, std::min(pp.min_part_px, cell * cell / 2))) {
      layer_done = true;
      continue;
    }
    const int bi = int(best - density.begin());
    const int cr = (bi / gc) * cell, cc = (bi % gc) * cell;
    // The layer pixel of that cell nearest its centre.
    cv::Point seed(-1, -1);
    double best_d2 = 1e18;
    for (int r = cr; r < std::min(depth.rows, cr + cell); ++r) {
      for (int c = cc; c < std::min(depth.cols, cc + cell); ++c) {
        const uint16_t d = depth.at<uint16_t>(r, c);
        if (inner.at<uint8_t>(r, c) || d < dlo || d >= dhi) continue;
        const double d2 = (r - cr - cell / 2.0) * (r - cr - cell / 2.0) + (c - cc - cell / 2.0) * (c - cc - cell / 2.0);
        if (d2 < best_d2) {
          best_d2 = d2;
          seed = {c, r};
        }
      }
    }
    if (seed.x < 0) continue;
    cv::Rect box;
    const int label = next_label;
    const int area = cv::floodFill(depth_f, flood, seed, cv::Scalar(0), &box, cv::Scalar(step), cv::Scalar(step),
                                   4 | cv::FLOODFILL_MASK_ONLY | (label << 8));
    Part part;
    part.label = label;
    part.bbox = box;
    part.area = area;
    part.measured = account(part, true);
    ++next_label;
    // Too small to matter: kept blocked but not reported.
    if (area >= pp.min_part_px) parts.push_back(part);
  }

  // Layers without a histogram peak of their own (an arm between the hand's and the body's
  // depths): grown from the largest pieces of what no peak reached.
  {
    // What is left is a few thousand pixels: labelled within their bounding box grown by one pixel
    // (so that every 4-neighbour of a left pixel inside the frame lies in it), not the whole frame.
    // Scan order within the box is that of the frame, so the labels are the same.
    const cv::Mat rest_full = inner == 0;
    const cv::Rect left_box = cv::boundingRect(rest_full);
    const cv::Rect rest_roi =
        left_box.empty() ? cv::Rect()
                         : cv::Rect(left_box.x - 1, left_box.y - 1, left_box.width + 2, left_box.height + 2) &
                               cv::Rect(0, 0, depth.cols, depth.rows);
    cv::Mat cc;  // labels of rest_roi
    const int n = rest_roi.empty() ? 1 : cv::connectedComponents(rest_full(rest_roi), cc, 8, CV_32S);
    std::vector<ComponentStats> pieces = rest_roi.empty() ? std::vector<ComponentStats>() : StatsOfLabels(cc, n);
    for (ComponentStats& piece : pieces) {
      if (!piece.area) continue;
      piece.x0 += rest_roi.x;
      piece.x1 += rest_roi.x;
      piece.y0 += rest_roi.y;
      piece.y1 += rest_roi.y;
    }
    std::vector<int> order(size_t(std::max(0, n - 1)));
    std::iota(order.begin(), order.end(), 1);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return pieces[size_t(a)].area > pieces[size_t(b)].area; });
    int extra = 0;
    for (int k : order) {
      const ComponentStats& piece = pieces[size_t(k)];
      if (extra >= 2 * pp.max_peaks || next_label > 254 || piece.area < pp.min_peak_px) break;
      // A seed: an interior pixel of the piece (its 4-neighbours in the piece, within a growing step
      // in depth), searched from the piece's middle row, so that a flying pixel at an edge does not
      // stand for the piece. A seed whose growing stays small is tried again elsewhere.
      const int top = piece.y0, left = piece.x0;
      const int w = piece.x1 - piece.x0 + 1, h = piece.y1 - piece.y0 + 1;
      const int mid_row = top + h / 2;
      const auto interior = [&](int r, int c) {
        if (r <= 0 || c <= 0 || r >= depth.rows - 1 || c >= depth.cols - 1) return false;
        const float d0 = depth_f.at<float>(r, c);
        const cv::Point nb[4] = {{c - 1, r}, {c + 1, r}, {c, r - 1}, {c, r + 1}};
        for (const cv::Point& q : nb) {
          if (cc.at<int>(q - rest_roi.tl()) != k || inner.at<uint8_t>(q) || std::abs(depth_f.at<float>(q) - d0) > step)
            return false;
        }
        return true;
      };
      // Every sizeable layer of the piece is grown (two people's trunks cut off from their heads may
      // be one piece): seeds are taken in scan order, and the scan resumes after the last seed (a
      // pixel passed over stays unusable: growing only takes pixels away).
      int scan_dr = 0, scan_c = left;
      for (int attempt = 0; attempt < 16 && next_label <= 254 && extra < 2 * pp.max_peaks; ++attempt) {
        cv::Point seed(-1, -1);
        for (; scan_dr < h && seed.x < 0; ++scan_dr, scan_c = left) {
          const int r = top + ((mid_row - top + scan_dr) % h);
          const int* l = cc.ptr<int>(r - rest_roi.y);
          for (int c = scan_c; c < left + w; ++c) {
            if (l[c - rest_roi.x] == k && !inner.at<uint8_t>(r, c) && interior(r, c)) {
              seed = {c, r};
              scan_c = c + 1;
              break;
            }
          }
          if (seed.x >= 0) break;
        }
        if (seed.x < 0) break;
        cv::Rect box;
        const int label = next_label++;
        const int area = cv::floodFill(depth_f, flood, seed, cv::Scalar(0), &box, cv::Scalar(step), cv::Scalar(step),
                                       4 | cv::FLOODFILL_MASK_ONLY | (label << 8));
        ++extra;
        if (area < pp.min_part_px) continue;
        Part part;
        part.label = label;
        part.bbox = box;
        part.area = area;
        parts.push_back(part);
      }
    }
  }

  // Part statistics and the person-size test.
  const double img_area = double(depth.rows) * depth.cols;
  for (Part& part : parts)
    if (!part.measured) part.measured = account(part, false);
  // One person cut in two by a nearer layer across it (a forearm raised across the chest or the
  // neck separates head and shoulders from the trunk): pieces at about the same depth, one above the
  // other in the image, become one part again before the person-size test.
  if (s.metric ? pp.merge_step_m > 0 : pp.merge_step_units > 0) {
    const double merge_units = s.metric ? pp.merge_step_m / s.unit_m : pp.merge_step_units;
    bool merged = true;
    while (merged) {
      merged = false;
      for (size_t i = 0; i < parts.size() && !merged; ++i) {
        for (size_t j = 0; j < parts.size() && !merged; ++j) {
          Part& a = parts[i];
          Part& b = parts[j];
          if (i == j || a.area == 0 || b.area == 0 || a.area < b.area) continue;
          if (std::abs(a.p50 - b.p50) > merge_units) continue;
          const int overlap_x = std::min(a.bbox.br().x, b.bbox.br().x) - std::max(a.bbox.x, b.bbox.x);
          if (overlap_x < 0.5 * std::min(a.bbox.width, b.bbox.width)) continue;
          const int gap_y = std::max(a.bbox.y, b.bbox.y) - std::min(a.bbox.br().y, b.bbox.br().y);
          const double z = s.metric ? a.p50 * s.unit_m : 0;
          const int max_gap = s.metric ? int(std::lround(pp.merge_gap_m * s.k.fy / z))
                                       : int(std::lround(pp.attach_margin_fraction * depth.rows));
          if (gap_y > max_gap) continue;
          // Same depth, stacked, close: b joins a.
          cv::Mat roi = inner(b.bbox);
          roi.setTo(a.label, roi == b.label);
          a.bbox |= b.bbox;
          a.area += b.area;
          b.area = 0;
          MergeHistogram(a, b);
          SetPercentiles(a);
          merged = true;
        }
      }
    }
    parts.erase(std::remove_if(parts.begin(), parts.end(), [](const Part& q) { return q.area == 0; }), parts.end());
  }
  for (Part& part : parts) {
    if (s.metric) {
      const double z = part.p50 * s.unit_m;
      const double mpp = z / s.k.fx;  // metres per pixel at the median depth
      const double area_m2 = part.area * mpp * mpp;
      const double w = part.bbox.width * mpp, h = part.bbox.height * z / s.k.fy;
      const double extent = (part.p95 - part.p05) * s.unit_m;
      part.wall = w > pp.max_width_m || h > pp.max_height_m || extent > pp.max_depth_extent_m ||
                  extent > pp.max_extent_per_width * w;
      part.person = area_m2 >= pp.min_area_m2 && h >= pp.min_height_m && !part.wall;
      if (!part.wall && area_m2 >= pp.min_area_m2 && pp.min_plane_rms_m > 0) {
        // A wall strip or a door is flat; a person is not: the RMS distance of the part's points
        // from their best plane (smallest principal axis of a sample).
        std::vector<cv::Point3d> pts;
        const int sample = std::max(1, int(std::sqrt(part.area / 400.0)));
        for (int r = part.bbox.y; r < part.bbox.br().y; r += sample) {
          const uint8_t* m = inner.ptr<uint8_t>(r);
          const uint16_t* d = depth.ptr<uint16_t>(r);
          for (int c = part.bbox.x; c < part.bbox.br().x; c += sample) {
            if (m[c] != part.label) continue;
            const double zz = d[c] * s.unit_m;
            pts.emplace_back(zz * (c - s.k.cx) / s.k.fx, zz * (r - s.k.cy) / s.k.fy, zz);
          }
        }
        if (pts.size() >= 10) {
          cv::Mat data(int(pts.size()), 3, CV_64F, pts.data());
          cv::Mat cov, mean;
          cv::calcCovarMatrix(data, cov, mean, cv::COVAR_NORMAL | cv::COVAR_ROWS | cv::COVAR_SCALE);
          cv::Mat evals;
          cv::eigen(cov, evals);
          if (std::sqrt(std::max(0.0, evals.at<double>(2))) < pp.min_plane_rms_m) {
            part.person = false;
            part.wall = true;
          }
        }
      }
    } else {
      const double f = part.area / img_area;
      part.person = f >= pp.min_area_fraction && f <= pp.max_area_fraction;
    }
  }
  // Attach layers in front of a person that overlap it in the image: metric, layers that are not
  // person-sized within reach; relative, smaller layers (a hand and forearm before the body).
  const double reach_units = s.metric ? 1.0 / s.unit_m : 1e9;
  for (size_t i = 0; i < parts.size(); ++i) {
    Part& a = parts[i];
    if (s.metric && a.person) continue;
    double best_overlap = 0;
    for (size_t j = 0; j < parts.size(); ++j) {
      const Part& b = parts[j];
      if (i == j || !b.person || b.attach_to >= 0) continue;
      if (!s.metric && b.area <= a.area) continue;
      if (!(a.p50 < b.p50) || b.p50 - a.p50 > reach_units) continue;
      // The person's box grown by the attach margin (an arm reaches out sideways).
      const int margin = int(std::lround(s.metric ? pp.attach_margin_m * s.k.fx / (b.p50 * s.unit_m)
                                                  : pp.attach_margin_fraction * depth.rows));
      const cv::Rect grown(b.bbox.x - margin, b.bbox.y - margin, b.bbox.width + 2 * margin, b.bbox.height + 2 * margin);
      const double overlap = double((a.bbox & grown).area()) / std::max(1, a.bbox.area());
      if (overlap >= 0.3 && overlap > best_overlap) {
        best_overlap = overlap;
        a.attach_to = int(j);
      }
    }
    if (a.attach_to >= 0) a.person = false;
  }

  // People: person-sized parts, largest first; the fallback is the nearest sizeable layer.
  std::vector<int> order;
  for (size_t i = 0; i < parts.size(); ++i)
    if (parts[i].person) order.push_back(int(i));
  if (order.empty()) {
    // No person-sized layer (a hand crop, a hand before an empty room): everything but the walls
    // is one stand-in person, whose nearest point is the hand.
    cv::Mat mask = avail.clone();
    for (const Part& q : parts)
      if (q.wall) mask.setTo(0, inner == q.label);
    WholeLayer(depth, s, mask, result);
    return result;
  }
  const bool fallback = false;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return parts[size_t(a)].area > parts[size_t(b)].area; });
  if (int(order.size()) > pp.max_people) order.resize(size_t(pp.max_people));
  // Lookup from flood label to person id.
  std::vector<uint8_t> label_to_id(256, 0);
  for (size_t n = 0; n < order.size(); ++n) label_to_id[size_t(parts[size_t(order[n])].label)] = uint8_t(n + 1);
  for (const Part& part : parts)
    if (part.attach_to >= 0) label_to_id[size_t(part.label)] = label_to_id[size_t(parts[size_t(part.attach_to)].label)];
  label_to_id[0] = label_to_id[1] = 0;
  // Every pixel of a part lies in its box, so outside the boxes of the parts that map to a person
  // the labels stay 0 (as initialised): the lookup covers their union only.
  cv::Rect mapped;
  for (const Part& part : parts)
    if (label_to_id[size_t(part.label)]) mapped |= part.bbox;
  const cv::Mat lut(1, 256, CV_8UC1, label_to_id.data());
  cv::Mat labels_roi = result.labels(mapped);
  cv::LUT(inner(mapped), lut, labels_roi);
  for (size_t n = 0; n < order.size(); ++n) {
    const Part& part = parts[size_t(order[n])];
    Person p;
    p.id = int(n + 1);
    cv::Rect box = part.bbox;
    for (const Part& q : parts)
      if (q.attach_to == order[n]) box |= q.bbox;
    p.bbox_px = box;
    p.mask = cv::Mat(box.size(), CV_8UC1);
    cv::compare(result.labels(box), cv::Scalar(p.id), p.mask, cv::CMP_EQ);
    p.area_px = cv::countNonZero(p.mask);
    p.depth_units = part.p50;
    p.depth_m = s.metric ? part.p50 * s.unit_m : kNaN;
    p.full_size = !fallback;
    result.people.push_back(std::move(p));
  }
  return result;
}

}  // namespace rgbdhand::internal
