// Hand points and their rotation-invariant 3D central moments (the pointing paper).

#include <algorithm>
#include <cmath>

#include "rgbdhand/camera.h"
#include "rgbdhand/error.h"
#include "rgbdhand/hand_features.h"

namespace rgbdhand {

std::vector<std::string> MomentParams::Validate() const {
  std::vector<std::string> p;
  if (!(relative_depth_scale > 0)) p.push_back("relative_depth_scale must be > 0");
  if (max_points < 10) p.push_back("max_points must be >= 10");
  return p;
}

std::vector<cv::Point3d> HandPoints(const HandObservation& hand, const HandDepth& depth, const MomentParams& params) {
  std::vector<cv::Point3d> pts;
  if (hand.mask.empty()) return pts;
  const int total = cv::countNonZero(hand.mask);
  if (total == 0) return pts;
  const int stride = std::max(1, (total + params.max_points - 1) / params.max_points);
  const bool has_depth = !depth.depth.empty() && depth.depth.type() == CV_16UC1;
  const bool metric = has_depth && depth.depth_unit_m > 0;
  int k = 0;
  for (int r = 0; r < hand.mask.rows; ++r) {
    const uint8_t* m = hand.mask.ptr<uint8_t>(r);
    for (int c = 0; c < hand.mask.cols; ++c) {
      if (!m[c]) continue;
      if (k++ % stride) continue;
      const int row = r + hand.bbox_px.y, col = c + hand.bbox_px.x;
      if (!has_depth) {
        pts.emplace_back(col, row, 0.0);
        continue;
      }
      if (row < 0 || col < 0 || row >= depth.depth.rows || col >= depth.depth.cols) continue;
      const uint16_t v = depth.depth.at<uint16_t>(row, col);
      if (v == 0) continue;
      if (metric) {
        pts.push_back(BackProject(depth.intrinsics, col, row, v * depth.depth_unit_m));
      } else {
        pts.emplace_back(col, row, v * params.relative_depth_scale);
      }
    }
  }
  return pts;
}

PrincipalAxes ComputePrincipalAxes(const std::vector<cv::Point3d>& points) {
  if (points.size() < 3) {
    throw InvalidArgument("ComputePrincipalAxes: at least 3 points are needed (got " + std::to_string(points.size()) +
                          ")");
  }
  PrincipalAxes out;
  out.count = static_cast<int>(points.size());
  cv::Point3d mean(0, 0, 0);
  for (const cv::Point3d& p : points) mean += p;
  mean *= 1.0 / double(points.size());
  cv::Matx33d cov = cv::Matx33d::zeros();
  for (const cv::Point3d& p : points) {
    const cv::Vec3d d(p.x - mean.x, p.y - mean.y, p.z - mean.z);
    cov += d * d.t();
  }
  cov *= 1.0 / double(points.size());
  cv::Mat evals, evecs;
  cv::eigen(cv::Mat(cov), evals, evecs);  // descending; rows are eigenvectors
  out.center_m = mean;
  for (int i = 0; i < 3; ++i) {
    out.eigenvalues[i] = std::max(0.0, evals.at<double>(i));
    const cv::Vec3d v(evecs.at<double>(i, 0), evecs.at<double>(i, 1), evecs.at<double>(i, 2));
    const double n = cv::norm(v);
    out.eigenvectors[size_t(i)] = n > 0 ? v / n : cv::Vec3d(0, 0, 1);
  }
  return out;
}

std::vector<double> CentralMoments3d(const std::vector<cv::Point3d>& points) {
  std::vector<double> f(kMomentFeatureCount, 0.0);
  if (points.size() < 4) return f;
  const PrincipalAxes pa = ComputePrincipalAxes(points);
  const cv::Point3d mean = pa.center_m;
  cv::Vec3d axis[3] = {pa.eigenvectors[0], pa.eigenvectors[1], pa.eigenvectors[2]};
  double l[3] = {pa.eigenvalues[0], pa.eigenvalues[1], pa.eigenvalues[2]};
  // Sign axes 1 and 2 by their third moment (skew >= 0), axis 3 = 1 x 2 (a proper frame).
  for (int i = 0; i < 2; ++i) {
    double m3 = 0;
    for (const cv::Point3d& p : points) {
      const double u = axis[i].dot(cv::Vec3d(p.x - mean.x, p.y - mean.y, p.z - mean.z));
      m3 += u * u * u;
    }
    if (m3 < 0) axis[i] = -axis[i];
  }
  axis[2] = axis[0].cross(axis[1]);
  double sd[3];
  for (int i = 0; i < 3; ++i) sd[i] = std::sqrt(l[i]);
  // Third-order moments m_pqr with p + q + r = 3, normalised by sd^p sd^q sd^r (zero where an axis
  // has no spread, e.g. a flat silhouette's third axis).
  static const int kOrders[10][3] = {{3, 0, 0}, {2, 1, 0}, {2, 0, 1}, {1, 2, 0}, {1, 1, 1},
                                     {1, 0, 2}, {0, 3, 0}, {0, 2, 1}, {0, 1, 2}, {0, 0, 3}};
  double m[10] = {};
  const double eps = 1e-9 * std::max(1e-300, sd[0]);
  for (const cv::Point3d& p : points) {
    const cv::Vec3d d(p.x - mean.x, p.y - mean.y, p.z - mean.z);
    double u[3];
    for (int i = 0; i < 3; ++i) u[i] = sd[i] > eps ? axis[i].dot(d) / sd[i] : 0.0;
    for (int k = 0; k < 10; ++k) {
      m[k] += std::pow(u[0], kOrders[k][0]) * std::pow(u[1], kOrders[k][1]) * std::pow(u[2], kOrders[k][2]);
    }
  }
  const double n = double(points.size());
  f[0] = sd[0] > 0 ? sd[1] / sd[0] : 0;
  f[1] = sd[0] > 0 ? sd[2] / sd[0] : 0;
  for (int k = 0; k < 10; ++k) f[2 + k] = m[k] / n;
  f[12] = std::log(std::max(1e-12, sd[0]));
  return f;
}

}  // namespace rgbdhand
