// Segmentation: method names, parameter validation, skin and mask mapping between the cameras.

#include "rgbdhand/segmentation.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "rgbdhand/error.h"
#include "seg_internal.h"

namespace rgbdhand {
namespace {

struct MethodName {
  SegmentMethod method;
  const char* name;
};
constexpr MethodName kMethods[] = {
    {SegmentMethod::kBand, "band"},   {SegmentMethod::kRect, "rect"},
    {SegmentMethod::kSphere, "sphere"}, {SegmentMethod::kGrow, "grow"},
    {SegmentMethod::kSphereGrow, "sphere-grow"},
};

using internal::Positive;
using internal::Range;
void Append(std::vector<std::string>& out, const std::string& prefix, const std::vector<std::string>& more) {
  for (const auto& m : more) out.push_back(prefix + m);
}

}  // namespace

std::string ToString(SegmentMethod method) {
  for (const auto& m : kMethods)
    if (m.method == method) return m.name;
  return "unknown";
}

std::optional<SegmentMethod> SegmentMethodFromString(std::string_view name) {
  std::string lower(name);
  for (auto& ch : lower) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  if (lower == "spheregrow" || lower == "sphere_grow") lower = "sphere-grow";
  for (const auto& m : kMethods)
    if (lower == m.name) return m.method;
  return std::nullopt;
}

std::vector<std::string> SegmentMethodNames() {
  std::vector<std::string> names;
  for (const auto& m : kMethods) names.push_back(m.name);
  return names;
}

std::vector<std::string> PlaneRemovalParams::Validate() const {
  std::vector<std::string> e;
  Range(e, "max_planes", max_planes, 0, 5);
  Range(e, "max_tilt_deg", max_tilt_deg, 0, 90);
  Range(e, "inlier_m", inlier_m, 1e-6, 0.5);
  Range(e, "min_inlier_fraction", min_inlier_fraction, 1e-6, 0.999);
  Range(e, "iterations", iterations, 1, 10000);
  Range(e, "sample_step_px", sample_step_px, 1, 32);
  return e;
}

std::vector<std::string> PersonParams::Validate() const {
  std::vector<std::string> e;
  Range(e, "min_depth_m", min_depth_m, 0, 100);
  if (!(max_depth_m > min_depth_m)) e.push_back("max_depth_m must be > min_depth_m");
  Range(e, "bin_width_m", bin_width_m, 1e-4, 2);
  Range(e, "bin_width_units", bin_width_units, 1, 65535);
  Range(e, "smooth_radius_bins", smooth_radius_bins, 0, 10);
  Range(e, "min_peak_px", min_peak_px, 1, 1e9);
  Range(e, "max_peaks", max_peaks, 1, 64);
  Range(e, "density_cell_px", density_cell_px, 1, 64);
  Positive(e, "grow_step_m", grow_step_m);
  Positive(e, "grow_step_units", grow_step_units);
  Positive(e, "min_area_m2", min_area_m2);
  Positive(e, "min_height_m", min_height_m);
  if (!(max_width_m > 0)) e.push_back("max_width_m must be > 0");
  if (!(max_height_m > min_height_m)) e.push_back("max_height_m must be > min_height_m");
  Positive(e, "max_depth_extent_m", max_depth_extent_m);
  Positive(e, "max_extent_per_width", max_extent_per_width);
  Range(e, "min_area_fraction", min_area_fraction, 1e-6, 1);
  if (!(max_area_fraction > min_area_fraction && max_area_fraction <= 1))
    e.push_back("max_area_fraction must be in (min_area_fraction, 1]");
  Range(e, "merge_step_m", merge_step_m, 0, 2);
  Range(e, "merge_gap_m", merge_gap_m, 0, 2);
  Range(e, "merge_step_units", merge_step_units, 0, 1e6);
  Range(e, "min_part_px", min_part_px, 1, 1e9);
  Range(e, "max_people", max_people, 1, 32);
  return e;
}

std::vector<std::string> CandidateParams::Validate() const {
  std::vector<std::string> e;
  Range(e, "max_hands_per_person", max_hands_per_person, 1, 2);
  Range(e, "max_hands_per_person_relative", max_hands_per_person_relative, 1, 2);
  if (robust_window_px != 1 && robust_window_px != 3 && robust_window_px != 5)
    e.push_back("robust_window_px must be 1, 3 or 5 (got " + std::to_string(robust_window_px) + ")");
  Range(e, "min_protrusion_m", min_protrusion_m, 0, 5);
  Range(e, "min_protrusion_units", min_protrusion_units, 0, 65535);
  Positive(e, "separation_m", separation_m);
  Range(e, "second_protrusion_m", second_protrusion_m, 0, 5);
  Positive(e, "max_below_top_m", max_below_top_m);
  Positive(e, "arm_end_gap_m", arm_end_gap_m);
  Positive(e, "arm_exclusion_m", arm_exclusion_m);
  Range(e, "second_shadow_m", second_shadow_m, 0, 1);
  Range(e, "max_attempts", max_attempts, 1, 10);
  Range(e, "separation_fraction", separation_fraction, 1e-6, 1);
  Range(e, "min_hand_px", min_hand_px, 1, 1e9);
  Range(e, "min_hand_area_m2", min_hand_area_m2, 0, 10);
  Range(e, "min_skin_px", min_skin_px, 1, 1e9);
  Positive(e, "max_palm_radius_m", max_palm_radius_m);
  Range(e, "max_palm_radius_fraction", max_palm_radius_fraction, 1e-6, 1);
  Positive(e, "max_hand_area_m2", max_hand_area_m2);
  Range(e, "max_exit_sectors", max_exit_sectors, 0, 16);
  return e;
}

std::vector<std::string> BandParams::Validate() const {
  std::vector<std::string> e;
  Positive(e, "offset_m", offset_m);
  Positive(e, "offset_units", offset_units);
  Positive(e, "half_body_m", half_body_m);
  Range(e, "half_body_fraction", half_body_fraction, 1e-6, 1);
  return e;
}

std::vector<std::string> RectParams::Validate() const {
  std::vector<std::string> e;
  Positive(e, "half_size_m", half_size_m);
  Range(e, "half_size_fraction", half_size_fraction, 1e-6, 1);
  Positive(e, "threshold_m", threshold_m);
  Positive(e, "threshold_units", threshold_units);
  return e;
}

std::vector<std::string> SphereParams::Validate() const {
  std::vector<std::string> e;
  Range(e, "radius_m", radius_m, 1e-4, 1);
  Range(e, "radius_fraction", radius_fraction, 1e-6, 1);
  Positive(e, "radius_units", radius_units);
  Range(e, "hold_palm_min_m", hold_palm_min_m, 0, 1);
  return e;
}

std::vector<std::string> GrowParams::Validate() const {
  std::vector<std::string> e;
  Positive(e, "step_m", step_m);
  Positive(e, "step_units", step_units);
  Range(e, "max_radius_m", max_radius_m, 1e-4, 2);
  Range(e, "max_radius_fraction", max_radius_fraction, 1e-6, 1);
  return e;
}

std::vector<std::string> FuseParams::Validate() const {
  std::vector<std::string> e;
  Range(e, "skin_dilate_px", skin_dilate_px, 0, 31);
  Range(e, "min_kept_fraction", min_kept_fraction, 0, 1);
  return e;
}

std::vector<std::string> ColorRimParams::Validate() const {
  std::vector<std::string> e;
  Range(e, "window_px", window_px, 1, 10);
  Range(e, "min_margin", min_margin, 0.0, 255.0);
  Range(e, "min_relative_margin", min_relative_margin, 0.0, 1.0);
  Range(e, "min_color_px_per_depth_px", min_color_px_per_depth_px, 0.0, 100.0);
  Range(e, "wrist_guard_px", wrist_guard_px, 0.0, 20.0);
  return e;
}

std::vector<std::string> SegmentationParams::Validate() const {
  std::vector<std::string> e;
  if (ToString(method) == "unknown") e.push_back("method is not a known SegmentMethod");
  Append(e, "planes.", planes.Validate());
  Append(e, "people.", people.Validate());
  Append(e, "candidates.", candidates.Validate());
  Append(e, "band.", band.Validate());
  Append(e, "rect.", rect.Validate());
  Append(e, "sphere.", sphere.Validate());
  Append(e, "grow.", grow.Validate());
  Append(e, "fuse.", fuse.Validate());
  Append(e, "shape.", shape.Validate());
  Append(e, "color_rim.", color_rim.Validate());
  Range(e, "fill_edge_holes_px", fill_edge_holes_px, 0, 5);
  if (edge_holes_connectivity != 4 && edge_holes_connectivity != 8) {
    e.push_back("edge_holes_connectivity must be 4 or 8 (got " + std::to_string(edge_holes_connectivity) + ")");
  }
  if (palm_holes_connectivity != 4 && palm_holes_connectivity != 8) {
    e.push_back("palm_holes_connectivity must be 4 or 8 (got " + std::to_string(palm_holes_connectivity) + ")");
  }
  Range(e, "palm_holes_max_radius_px", palm_holes_max_radius_px, 1.0, 1000.0);
  return e;
}

namespace internal {

namespace {

// A region mask and its depth image: 8-bit and 16-bit, the same size.
void CheckMaskAndDepth(const cv::Mat& mask, const cv::Mat& depth, const char* what) {
  RequireType(mask, CV_8UC1, what, "mask");
  RequireType(depth, CV_16UC1, what, "depth");
  if (mask.size() != depth.size()) {
    throw InvalidArgument(std::string(what) + ": mask is " + SizeString(mask.size()) + " but depth is " +
                          SizeString(depth.size()));
  }
}

// The farthest reading of a mask pixel in each 3x3 neighbourhood (0 where none): a reading behind
// it is a flying pixel between the region and what lies behind.
cv::Mat FarthestMaskReading(const cv::Mat& mask, const cv::Mat& depth) {
  cv::Mat region_depth(depth.size(), CV_16UC1, cv::Scalar(0)), behind;
  depth.copyTo(region_depth, mask);
  cv::dilate(region_depth, behind, cv::Mat(3, 3, CV_8UC1, cv::Scalar(1)), {-1, -1}, 1, cv::BORDER_CONSTANT,
             cv::Scalar(0));
  return behind;
}

}  // namespace

void AddDepthHoles(cv::Mat& mask, const cv::Mat& depth, int radius_px, int connectivity) {
  CheckMaskAndDepth(mask, depth, "AddDepthHoles");
  if (connectivity != 4 && connectivity != 8) {
    throw InvalidArgument("AddDepthHoles: connectivity must be 4 or 8 (got " + std::to_string(connectivity) + ")");
  }
  if (radius_px <= 0 || mask.empty()) return;
  const int k = 2 * radius_px + 1;
  cv::Mat kernel(k, k, CV_8UC1, cv::Scalar(1));
  if (connectivity == 4) {  // the city-block ball
    for (int y = 0; y < k; ++y) {
      for (int x = 0; x < k; ++x) kernel.at<uint8_t>(y, x) = std::abs(x - radius_px) + std::abs(y - radius_px) <= radius_px;
    }
  }
  cv::Mat grown;
  cv::dilate(mask, grown, kernel);
  mask |= grown & (depth == 0);
}

void AddTightEdges(cv::Mat& mask, const cv::Mat& depth, int radius_px) {
  CheckMaskAndDepth(mask, depth, "AddTightEdges");
  if (radius_px <= 0 || mask.empty()) return;
  cv::Mat within;
  cv::dilate(mask, within, cv::Mat(2 * radius_px + 1, 2 * radius_px + 1, CV_8UC1, cv::Scalar(1)));
  cv::Mat ones, count;  // mask pixels in each 3x3 neighbourhood (the pixel itself is never one)
  cv::threshold(mask, ones, 0, 1, cv::THRESH_BINARY);
  cv::boxFilter(ones, count, CV_16U, {3, 3}, {-1, -1}, false, cv::BORDER_CONSTANT);
  const cv::Mat behind = FarthestMaskReading(mask, depth);
  for (int r = 0; r < mask.rows; ++r) {
    uint8_t* m = mask.ptr<uint8_t>(r);
    const uint8_t* w = within.ptr<uint8_t>(r);
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const uint16_t* n = count.ptr<uint16_t>(r);
    const uint16_t* b = behind.ptr<uint16_t>(r);
    for (int c = 0; c < mask.cols; ++c) {
      if (!m[c] && w[c] && n[c] >= 2 && (d[c] == 0 || d[c] > b[c])) m[c] = 255;
    }
  }
}

void AddRimPixels(cv::Mat& mask, const cv::Mat& depth) {
  CheckMaskAndDepth(mask, depth, "AddRimPixels");
  if (mask.empty()) return;
  const int rows = mask.rows, cols = mask.cols;
  // Padded 0/1 copy (so the neighbours of border pixels need no tests) and the farthest mask
  // reading of each 3x3 neighbourhood.
  cv::Mat in(rows + 2, cols + 2, CV_8UC1, cv::Scalar(0));
  cv::threshold(mask, in(cv::Rect(1, 1, cols, rows)), 0, 1, cv::THRESH_BINARY);
  const cv::Mat behind = FarthestMaskReading(mask, depth);
  for (int r = 0; r < rows; ++r) {
    const uint8_t* up = in.ptr<uint8_t>(r) + 1;  // padded rows r, r + 1, r + 2 = image rows r - 1, r, r + 1
    const uint8_t* mid = in.ptr<uint8_t>(r + 1) + 1;
    const uint8_t* down = in.ptr<uint8_t>(r + 2) + 1;
    const uint16_t* d = depth.ptr<uint16_t>(r);
    const uint16_t* b = behind.ptr<uint16_t>(r);
    uint8_t* m = mask.ptr<uint8_t>(r);
    for (int c = 0; c < cols; ++c) {
      if (mid[c] || (d[c] != 0 && d[c] <= b[c])) continue;
      const int edge = up[c] + down[c] + mid[c - 1] + mid[c + 1];
      const int corner = up[c - 1] + up[c + 1] + down[c - 1] + down[c + 1];
      if (edge >= 1 && 2 * edge + corner >= 3) m[c] = 255;
    }
  }
}

}  // namespace internal

cv::Mat SkinMaskAtDepth(const cv::Mat& depth, double depth_unit_m, const RgbdCalibration& calibration,
                        const cv::Mat& skin_mask_color, cv::Rect roi) {
  internal::RequireType(depth, CV_16UC1, "SkinMaskAtDepth", "depth");
  internal::RequireType(skin_mask_color, CV_8UC1, "SkinMaskAtDepth", "skin_mask_color");
  const cv::Rect full(0, 0, depth.cols, depth.rows);
  if (roi.empty()) roi = full;
  roi &= full;
  cv::Mat out(roi.size(), CV_8UC1, cv::Scalar(0));
  if (roi.empty()) return out;
  const int sw = skin_mask_color.cols, sh = skin_mask_color.rows;
  if (!(depth_unit_m > 0)) {
    // Relative depth: no geometry; the colour is taken as registered and scaled to the depth size.
    const double sx = double(sw) / depth.cols, sy = double(sh) / depth.rows;
    for (int r = 0; r < roi.height; ++r) {
      const int row = std::min(sh - 1, int((r + roi.y + 0.5) * sy));
      const uint8_t* s = skin_mask_color.ptr<uint8_t>(row);
      uint8_t* o = out.ptr<uint8_t>(r);
      for (int c = 0; c < roi.width; ++c) {
        const int col = std::min(sw - 1, int((c + roi.x + 0.5) * sx));
        o[c] = s[col] ? 255 : 0;
      }
    }
    return out;
  }
  internal::RequireSize(depth, calibration.depth.size(), "SkinMaskAtDepth", "depth", "the calibration's depth size");
  internal::RequireSize(skin_mask_color, calibration.color.size(), "SkinMaskAtDepth", "skin_mask_color",
                        "the calibration's colour size");
  const CameraIntrinsics& kd = calibration.depth;
  const CameraIntrinsics& kc = calibration.color;
  const cv::Matx33d& R = calibration.depth_to_color.rotation;
  const cv::Vec3d& T = calibration.depth_to_color.translation_m;
  for (int r = 0; r < roi.height; ++r) {
    const int row = r + roi.y;
    const uint16_t* d = depth.ptr<uint16_t>(row);
    uint8_t* o = out.ptr<uint8_t>(r);
    const double yn = (row - kd.cy) / kd.fy;
    for (int c = 0; c < roi.width; ++c) {
      const int col = c + roi.x;
      if (!d[col]) continue;
      const double z = d[col] * depth_unit_m;
      const double xn = (col - kd.cx) / kd.fx;
      const double px = xn * z, py = yn * z;
      const double qx = R(0, 0) * px + R(0, 1) * py + R(0, 2) * z + T[0];
      const double qy = R(1, 0) * px + R(1, 1) * py + R(1, 2) * z + T[1];
      const double qz = R(2, 0) * px + R(2, 1) * py + R(2, 2) * z + T[2];
      if (!(qz > 0)) continue;
      const int u = int(std::lround(kc.fx * qx / qz + kc.cx));
      const int v = int(std::lround(kc.fy * qy / qz + kc.cy));
      if (u < 0 || v < 0 || u >= sw || v >= sh) continue;
      o[c] = skin_mask_color.at<uint8_t>(v, u) ? 255 : 0;
    }
  }
  return out;
}

cv::Mat HandMaskToColor(const HandObservation& hand, const cv::Mat& depth, double depth_unit_m,
                        const RgbdCalibration& calibration) {
  internal::RequireType(depth, CV_16UC1, "HandMaskToColor", "depth");
  cv::Mat out(calibration.color.size(), CV_8UC1, cv::Scalar(0));
  if (hand.mask.empty() || out.empty()) return out;
  const cv::Rect full(0, 0, depth.cols, depth.rows);
  const cv::Rect box = hand.bbox_px & full;
  if (!(depth_unit_m > 0)) {
    // Relative depth: registered, scaled.
    cv::Mat labels(depth.size(), CV_8UC1, cv::Scalar(0));
    hand.mask(cv::Rect(box.x - hand.bbox_px.x, box.y - hand.bbox_px.y, box.width, box.height)).copyTo(labels(box));
    cv::resize(labels, out, out.size(), 0, 0, cv::INTER_NEAREST);
    return out;
  }
  const CameraIntrinsics& kd = calibration.depth;
  const CameraIntrinsics& kc = calibration.color;
  // Each mask pixel's footprint in the colour image is about (fc / fd) pixels wide: splat a square.
  const int half = std::max(0, int(std::ceil(0.5 * kc.fx / kd.fx)) - 0);
  for (int r = 0; r < box.height; ++r) {
    const int row = r + box.y;
    const uint8_t* m = hand.mask.ptr<uint8_t>(row - hand.bbox_px.y);
    const uint16_t* d = depth.ptr<uint16_t>(row);
    for (int c = 0; c < box.width; ++c) {
      const int col = c + box.x;
      if (!m[col - hand.bbox_px.x]) continue;
      double z = d[col] * depth_unit_m;
      if (!(z > 0)) z = hand.mean_depth_units * depth_unit_m;  // holes filled inside the mask
      if (!(z > 0)) continue;
      const cv::Point3d p = Transform(calibration.depth_to_color, BackProject(kd, col, row, z));
      const cv::Point2d q = Project(kc, p);
      if (!std::isfinite(q.x)) continue;
      const int u = int(std::lround(q.x)), v = int(std::lround(q.y));
      const cv::Rect sq = cv::Rect(u - half, v - half, 2 * half + 1, 2 * half + 1) & cv::Rect(0, 0, out.cols, out.rows);
      if (!sq.empty()) out(sq).setTo(255);
    }
  }
  return out;
}

}  // namespace rgbdhand
