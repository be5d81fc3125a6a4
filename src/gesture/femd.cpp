// FEMD (Ren, Yuan, Meng, Zhang 2013): finger signatures and their distance, solved with cv::EMD.

#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "rgbdhand/error.h"
#include "rgbdhand/hand_features.h"

namespace rgbdhand {

std::vector<std::string> FemdParams::Validate() const {
  std::vector<std::string> p;
  if (!(beta >= 0 && beta <= 1)) p.push_back("beta must be in [0, 1] (got " + std::to_string(beta) + ")");
  return p;
}

FemdSignature MakeFemdSignature(const CenterDistanceCurve& curve, const std::vector<FingerSegment>& segments) {
  FemdSignature sig;
  for (const FingerSegment& s : segments) {
    if (!(s.area > 0)) continue;
    FemdCluster c;
    c.begin_deg = curve.AngleDeg(s.begin) - 0.5 * curve.step_deg;
    c.end_deg = curve.AngleDeg(s.end) + 0.5 * curve.step_deg;
    c.weight = s.area / (2 * std::numbers::pi);
    sig.push_back(c);
  }
  return sig;
}

double Femd(const FemdSignature& a, const FemdSignature& b, const FemdParams& params) {
  double wa = 0, wb = 0;
  for (const FemdCluster& c : a) wa += c.weight;
  for (const FemdCluster& c : b) wb += c.weight;
  const double e_empty = std::abs(wa - wb);
  double e_move = 0;
  if (!a.empty() && !b.empty()) {
    // Signature rows: weight, angle (the angle column is informational: the ground distance is given
    // as a user cost matrix).
    cv::Mat sa(static_cast<int>(a.size()), 2, CV_32F), sb(static_cast<int>(b.size()), 2, CV_32F);
    for (int i = 0; i < sa.rows; ++i) {
      sa.at<float>(i, 0) = static_cast<float>(a[i].weight);
      sa.at<float>(i, 1) = static_cast<float>(a[i].center_deg());
    }
    for (int j = 0; j < sb.rows; ++j) {
      sb.at<float>(j, 0) = static_cast<float>(b[j].weight);
      sb.at<float>(j, 1) = static_cast<float>(b[j].center_deg());
    }
    cv::Mat cost(sa.rows, sb.rows, CV_32F);
    for (int i = 0; i < sa.rows; ++i) {
      for (int j = 0; j < sb.rows; ++j) {
        cost.at<float>(i, j) = static_cast<float>(std::abs(a[i].center_deg() - b[j].center_deg()) / 360.0);
      }
    }
    cv::Mat flow;
    cv::EMD(sa, sb, cv::DIST_USER, cost, nullptr, flow);
    for (int i = 0; i < sa.rows; ++i) {
      for (int j = 0; j < sb.rows; ++j) e_move += double(flow.at<float>(i, j)) * double(cost.at<float>(i, j));
    }
  }
  return params.beta * e_move + (1 - params.beta) * e_empty;
}

}  // namespace rgbdhand
