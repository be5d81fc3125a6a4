#pragma once

// Designed hands for the gesture tests: a disc palm with rectangular fingers and a wrist stub.

#include <cmath>
#include <numbers>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "rgbdhand/hand.h"

namespace rgbdhand::test {

struct DesignedHand {
  cv::Size size{320, 320};
  cv::Point2d center{160, 170};
  double radius_px = 40;
  double finger_width_px = 16;
  double finger_length_px = 95;         ///< From the centre to the tip.
  std::vector<double> finger_angles_deg;  ///< Image angles (0 = +x, 90 = up).
  double rotation_deg = 0;              ///< Rotates the whole hand (fingers and wrist) in the image.
  std::vector<double> spike_angles_deg;  ///< Designed noise: 1 px wide lines sticking out of the palm.
  double spike_length_px = 48;           ///< From the palm's edge.
  /// Touching fingers: parallel fingers pointing along +90 (then rotated), side by side with no gap,
  /// centred on the palm's axis, each a rectangle with a round cap (radius = half the width) from
  /// the palm centre to its length (from the centre to the cap's end).
  std::vector<double> touching_lengths_px;
};

inline cv::Point2d Dir(double image_angle_deg) {
  const double a = image_angle_deg * std::numbers::pi / 180.0;
  return {std::cos(a), -std::sin(a)};
}

/// The hand as a HandObservation with the ground truth of its shape (bbox = whole image).
inline HandObservation MakeDesignedHand(const DesignedHand& d) {
  cv::Mat mask = cv::Mat::zeros(d.size, CV_8UC1);
  cv::circle(mask, cv::Point(cvRound(d.center.x), cvRound(d.center.y)), cvRound(d.radius_px), 255, cv::FILLED);
  auto rect = [&](double angle_deg, double from, double to, double width) {
    const cv::Point2d u = Dir(angle_deg), v(-u.y, u.x);
    const cv::Point2d a = d.center + from * u, b = d.center + to * u;
    std::vector<cv::Point> poly;
    for (const cv::Point2d& p : {a + 0.5 * width * v, b + 0.5 * width * v, b - 0.5 * width * v, a - 0.5 * width * v}) {
      poly.emplace_back(cvRound(p.x), cvRound(p.y));
    }
    cv::fillConvexPoly(mask, poly, 255);
  };
  for (double a : d.finger_angles_deg) rect(a + d.rotation_deg, 0, d.finger_length_px, d.finger_width_px);
  {
    const double w = d.finger_width_px;
    const int n = static_cast<int>(d.touching_lengths_px.size());
    const cv::Point2d u = Dir(90 + d.rotation_deg), v(-u.y, u.x);
    for (int k = 0; k < n; ++k) {
      const cv::Point2d base = d.center + ((k - 0.5 * (n - 1)) * w) * v;
      const cv::Point2d cap = base + (d.touching_lengths_px[k] - 0.5 * w) * u;
      std::vector<cv::Point> poly;
      for (const cv::Point2d& p : {base + 0.5 * w * v, cap + 0.5 * w * v, cap - 0.5 * w * v, base - 0.5 * w * v}) {
        poly.emplace_back(cvRound(p.x), cvRound(p.y));
      }
      cv::fillConvexPoly(mask, poly, 255);
      cv::circle(mask, cv::Point(cvRound(cap.x), cvRound(cap.y)), cvRound(0.5 * w), 255, cv::FILLED);
    }
  }
  for (double a : d.spike_angles_deg) {
    const cv::Point2d tip = d.center + (d.radius_px + d.spike_length_px) * Dir(a + d.rotation_deg);
    cv::line(mask, cv::Point(cvRound(d.center.x), cvRound(d.center.y)), cv::Point(cvRound(tip.x), cvRound(tip.y)), 255, 1);
  }
  const double wrist_angle = 270 + d.rotation_deg;
  const double wrist_width = 1.3 * d.radius_px, wrist_reach = 1.25 * d.radius_px;
  rect(wrist_angle, 0, wrist_reach, wrist_width);
  HandObservation h;
  h.id = 1;
  h.bbox_px = cv::Rect(0, 0, d.size.width, d.size.height);
  h.mask = mask;
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  size_t best = 0;
  for (size_t i = 0; i < contours.size(); ++i) {
    if (contours[i].size() > contours[best].size()) best = i;
  }
  h.contour = contours[best];
  const cv::Point2d u = Dir(wrist_angle), v(-u.y, u.x);
  h.wrist_found = true;
  h.wrist_a_px = d.center + wrist_reach * u + 0.5 * wrist_width * v;
  h.wrist_b_px = d.center + wrist_reach * u - 0.5 * wrist_width * v;
  h.palm_center_px = d.center;
  h.palm_radius_px = d.radius_px;
  h.axis_dir = -u;
  h.area_px = cv::countNonZero(mask);
  return h;
}

}  // namespace rgbdhand::test
