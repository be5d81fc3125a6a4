// People as grown depth layers (the surveillance thesis): floor/ceiling planes removed (RANSAC),
// histogram of valid depths, smoothed, peaks, a region grown from each peak's densest point,
// person-sized layers kept; smaller layers in front of a person (a hand cut off from its arm by a
// depth jump) are attached to it.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "seg_internal.h"

namespace rgbdhand::internal {
namespace {

struct Part {
  int label = 0;  // value in the flood mask
  cv::Rect bbox;
  int area = 0;
  double p05 = 0, p50 = 0, p95 = 0;  // depth percentiles, units
  bool person = false;
  bool wall = false;  // flat or wider/taller than a person: never a person, not even as a fallback
  int attach_to = -1;  // index of the part it joins
};

// Marks points of near-horizontal planes as unavailable (avail = 0). Metric depth only.
void RemovePlanes(const cv::Mat& depth, const DepthScale& s, const PlaneRemovalParams& p, cv::Mat& avail) {
  std::vector<cv::Point3f> pts;
  pts.reserve(size_t(depth.rows / p.sample_step_px + 1) * size_t(depth.cols / p.sample_step_px + 1));
  for (int r = 0; r < depth.rows; r += p.sample_step_px) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const uint8_t* a = avail.ptr<uint8_t>(r);
    for (int c = 0; c < depth.cols; c += p.sample_step_px) {
      if (!a[c]) continue;
      const double z = d[c] * s.unit_m;
      pts.emplace_back(float(z * (c - s.k.cx) / s.k.fx), float(z * (r - s.k.cy) / s.k.fy), float(z));
    }
  }
  if (pts.size() < 50) return;
  const double min_ny = std::cos(p.max_tilt_deg * CV_PI / 180.0);
  const size_t needed = size_t(std::ceil(p.min_inlier_fraction * double(pts.size())));
  cv::RNG rng(0x5E6D);  // fixed seed: deterministic
  std::vector<cv::Vec4d> planes;
  for (int plane = 0; plane < p.max_planes && pts.size() >= 3; ++plane) {
    cv::Vec4d best;
    size_t best_count = 0;
    const int n = int(pts.size());
    for (int it = 0; it < p.iterations; ++it) {
      const cv::Point3f& a = pts[rng.uniform(0, n)];
      const cv::Point3f& b = pts[rng.uniform(0, n)];
      const cv::Point3f& c = pts[rng.uniform(0, n)];
      cv::Vec3d nv = cv::Vec3d(b.x - a.x, b.y - a.y, b.z - a.z).cross(cv::Vec3d(c.x - a.x, c.y - a.y, c.z - a.z));
      const double len = cv::norm(nv);
      if (len < 1e-9) continue;
      nv /= len;
      if (std::abs(nv[1]) < min_ny) continue;
      const double off = -(nv[0] * a.x + nv[1] * a.y + nv[2] * a.z);
      size_t count = 0;
      for (const auto& q : pts)
        if (std::abs(nv[0] * q.x + nv[1] * q.y + nv[2] * q.z + off) < p.inlier_m) ++count;
      if (count > best_count) {
        best_count = count;
        best = {nv[0], nv[1], nv[2], off};
      }
    }
    if (best_count < needed || best_count == 0) break;
    planes.push_back(best);
    pts.erase(std::remove_if(pts.begin(), pts.end(),
                             [&](const cv::Point3f& q) {
                               return std::abs(best[0] * q.x + best[1] * q.y + best[2] * q.z + best[3]) < p.inlier_m;
                             }),
              pts.end());
  }
  if (planes.empty()) return;
  for (int r = 0; r < depth.rows; ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    uint8_t* a = avail.ptr<uint8_t>(r);
    const double yn = (r - s.k.cy) / s.k.fy;
    for (int c = 0; c < depth.cols; ++c) {
      if (!a[c]) continue;
      const double z = d[c] * s.unit_m;
      const double x = z * (c - s.k.cx) / s.k.fx, y = z * yn;
      for (const auto& pl : planes) {
        if (std::abs(pl[0] * x + pl[1] * y + pl[2] * z + pl[3]) < p.inlier_m) {
          a[c] = 0;
          break;
        }
      }
    }
  }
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
  for (int r = 0; r < depth.rows; ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const uint8_t* a = avail.ptr<uint8_t>(r);
    for (int c = 0; c < depth.cols; ++c)
      if (a[c]) hist[size_t(std::min(nbins - 1, int((d[c] - lo_units) / bw)))] += 1;
  }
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

  // Region growing from each peak's densest point. The flood mask holds 1 = blocked (unavailable),
  // k >= 2 = grown part k; floodFill never enters a non-zero mask pixel.
  cv::Mat flood(depth.rows + 2, depth.cols + 2, CV_8UC1, cv::Scalar(1));
  cv::Mat inner = flood(cv::Rect(1, 1, depth.cols, depth.rows));
  inner.setTo(0, avail);
  cv::Mat depth_f;
  depth.convertTo(depth_f, CV_32F);
  const double step = s.metric ? pp.grow_step_m / s.unit_m : pp.grow_step_units;
  const int cell = pp.density_cell_px;
  const int gr = (depth.rows + cell - 1) / cell, gc = (depth.cols + cell - 1) / cell;
  std::vector<int> density(size_t(gr) * size_t(gc));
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
    for (int r = 0; r < depth.rows; ++r) {
      const uint16_t* d = depth.ptr<uint16_t>(r);
      const uint8_t* m = inner.ptr<uint8_t>(r);
      int* drow = density.data() + size_t(r / cell) * size_t(gc);
      for (int c = 0; c < depth.cols; ++c)
        if (!m[c] && d[c] >= dlo && d[c] < dhi) ++drow[c / cell];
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
    if (area < pp.min_part_px) {
      // Too small to matter: keep it blocked but do not report it.
      ++next_label;
      continue;
    }
    ++next_label;
    Part part;
    part.label = label;
    part.bbox = box;
    part.area = area;
    parts.push_back(part);
  }

  // Layers without a histogram peak of their own (an arm between the hand's and the body's
  // depths): grown from the largest pieces of what no peak reached.
  {
    cv::Mat rest = inner == 0;
    cv::Mat cc, stats, cents;
    const int n = cv::connectedComponentsWithStats(rest, cc, stats, cents, 8, CV_32S);
    std::vector<int> order(size_t(std::max(0, n - 1)));
    std::iota(order.begin(), order.end(), 1);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
      return stats.at<int>(a, cv::CC_STAT_AREA) > stats.at<int>(b, cv::CC_STAT_AREA);
    });
    int extra = 0;
    for (int k : order) {
      if (extra >= pp.max_peaks || next_label > 254 || stats.at<int>(k, cv::CC_STAT_AREA) < pp.min_peak_px) break;
      // A seed: the piece's pixel at its first row's middle run (any pixel of the piece will do).
      const int top = stats.at<int>(k, cv::CC_STAT_TOP), left = stats.at<int>(k, cv::CC_STAT_LEFT);
      const int w = stats.at<int>(k, cv::CC_STAT_WIDTH), h = stats.at<int>(k, cv::CC_STAT_HEIGHT);
      cv::Point seed(-1, -1);
      const int mid_row = top + h / 2;
      for (int dr = 0; dr < h && seed.x < 0; ++dr) {
        const int r = top + ((mid_row - top + dr) % h);
        const int* l = cc.ptr<int>(r);
        for (int c = left; c < left + w; ++c) {
          if (l[c] == k && !inner.at<uint8_t>(r, c)) {
            seed = {c, r};
            break;
          }
        }
      }
      if (seed.x < 0) continue;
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

  // Part statistics and the person-size test.
  std::vector<uint16_t> ds;
  const double img_area = double(depth.rows) * depth.cols;
  for (Part& part : parts) {
    ds.clear();
    for (int r = part.bbox.y; r < part.bbox.br().y; ++r) {
      const uint8_t* m = inner.ptr<uint8_t>(r);
      const uint16_t* d = depth.ptr<uint16_t>(r);
      for (int c = part.bbox.x; c < part.bbox.br().x; ++c)
        if (m[c] == part.label) ds.push_back(d[c]);
    }
    if (ds.empty()) continue;
    auto pct = [&](double q) {
      auto it = ds.begin() + std::ptrdiff_t(std::min(ds.size() - 1, size_t(q * double(ds.size()))));
      std::nth_element(ds.begin(), it, ds.end());
      return double(*it);
    };
    part.p05 = pct(0.05);
    part.p50 = pct(0.5);
    part.p95 = pct(0.95);
    if (s.metric) {
      const double z = part.p50 * s.unit_m;
      const double mpp = z / s.k.fx;  // metres per pixel at the median depth
      const double area_m2 = part.area * mpp * mpp;
      const double w = part.bbox.width * mpp, h = part.bbox.height * z / s.k.fy;
      const double extent = (part.p95 - part.p05) * s.unit_m;
      part.wall = w > pp.max_width_m || h > pp.max_height_m || extent > pp.max_depth_extent_m;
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
  cv::Mat lut(1, 256, CV_8UC1, label_to_id.data());
  cv::LUT(inner, lut, result.labels);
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
