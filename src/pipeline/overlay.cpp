// The picture of a FrameResult (overlay.h).

#include "rgbdhand/overlay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/error.h"

namespace rgbdhand {
namespace {

cv::Point Scaled(const cv::Point2d& p, int s) {
  return cv::Point(static_cast<int>(std::lround((p.x + 0.5) * s - 0.5)),
                   static_cast<int>(std::lround((p.y + 0.5) * s - 0.5)));
}

void Label(cv::Mat& img, const std::string& text, cv::Point org, const cv::Scalar& color, double size = 0.45) {
  int base = 0;
  const cv::Size ts = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, size, 1, &base);
  org.x = std::clamp(org.x, 0, std::max(0, img.cols - ts.width - 1));
  org.y = std::clamp(org.y, ts.height + 1, std::max(ts.height + 1, img.rows - base - 1));
  cv::rectangle(img, org + cv::Point(-1, base), org + cv::Point(ts.width + 1, -ts.height - 1), cv::Scalar(0, 0, 0),
                cv::FILLED);
  cv::putText(img, text, org, cv::FONT_HERSHEY_SIMPLEX, size, color, 1, cv::LINE_AA);
}

/// Depth as 8-bit: near = 255, far = 0 (0 stays 0 = no reading).
cv::Mat DepthTo8(const cv::Mat& depth, double unit_m, double min_m, double max_m) {
  double lo = min_m, hi = max_m;
  double scale_units = unit_m;
  if (unit_m <= 0) {  // relative depth: the frame's own range
    double mn = 0, mx = 0;
    cv::minMaxLoc(depth, &mn, &mx, nullptr, nullptr, depth > 0);
    lo = mn;
    hi = std::max(mx, mn + 1);
    scale_units = 1;
  }
  cv::Mat out(depth.size(), CV_8UC1);
  const double a = -255.0 / (hi - lo), b = 255.0 * hi / (hi - lo);
  for (int r = 0; r < depth.rows; ++r) {
    const uint16_t* d = depth.ptr<uint16_t>(r);
    uint8_t* o = out.ptr<uint8_t>(r);
    for (int c = 0; c < depth.cols; ++c) {
      if (d[c] == 0) {
        o[c] = 0;
        continue;
      }
      const double v = a * (d[c] * scale_units) + b;
      o[c] = static_cast<uint8_t>(std::clamp(v, 1.0, 255.0));
    }
  }
  return out;
}

void DrawHands(cv::Mat& img, const RgbdFrame& frame, const FrameResult& r, const OverlayOptions& o, bool tint) {
  const int s = o.scale;
  // Tints first, then every outline, so one hand's tint never covers another's marks.
  for (const HandResult& hr : r.hands) {
    const HandObservation& h = hr.hand;
    const cv::Mat& pixels = h.Silhouette();
    if (!tint || pixels.empty()) continue;
    const cv::Scalar col = IdColor(r.tracked ? hr.track_id : h.id);
    cv::Mat mask_big;
    cv::resize(pixels, mask_big, pixels.size() * s, 0, 0, cv::INTER_NEAREST);
    const cv::Rect roi(h.bbox_px.x * s, h.bbox_px.y * s, mask_big.cols, mask_big.rows);
    const cv::Rect clipped = roi & cv::Rect(0, 0, img.cols, img.rows);
    if (clipped.area() == 0) continue;
    cv::Mat dst = img(clipped);
    cv::Mat tinted;
    cv::addWeighted(dst, 0.55, cv::Mat(dst.size(), dst.type(), col), 0.45, 0, tinted);
    tinted.copyTo(dst, mask_big(clipped - roi.tl()));
  }
  for (const HandResult& hr : r.hands) {
    const HandObservation& h = hr.hand;
    const int color_id = r.tracked ? hr.track_id : h.id;
    const cv::Scalar col = IdColor(color_id);
    if (!h.contour.empty()) {
      std::vector<cv::Point> c;
      c.reserve(h.contour.size());
      for (const cv::Point& p : h.contour) c.push_back(Scaled(p, s));
      cv::polylines(img, c, true, col, 1, cv::LINE_AA);
    }
    cv::circle(img, Scaled(h.palm_center_px, s), std::max(2, static_cast<int>(h.palm_radius_px * s)),
               cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
    if (h.wrist_found) cv::line(img, Scaled(h.wrist_a_px, s), Scaled(h.wrist_b_px, s), cv::Scalar(255, 255, 0), 1);
    for (const Fingertip& t : h.fingertips) {
      cv::line(img, Scaled(h.palm_center_px, s), Scaled(t.px, s), col, 1, cv::LINE_AA);
      cv::circle(img, Scaled(t.px, s), 3, cv::Scalar(0, 255, 255), cv::FILLED, cv::LINE_AA);
    }
    cv::circle(img, Scaled(h.palm_center_px, s), 2, cv::Scalar(0, 0, 255), cv::FILLED);
    if (hr.pointing) {
      const PointingResult& p = *hr.pointing;
      const cv::Point3d end3 = p.surface_hit ? p.surface_hit->point_m
                               : p.plane_hit_m ? *p.plane_hit_m
                                               : p.ray.origin_m + cv::Point3d(p.ray.direction) * o.ray_length_m;
      const CameraIntrinsics& k = frame.calibration.depth;
      const cv::Point2d a = Project(k, p.ray.origin_m);
      cv::Point2d b = end3.z > 0.05 ? Project(k, end3) : a;
      cv::line(img, Scaled(a, s), Scaled(b, s), cv::Scalar(255, 0, 255), 2, cv::LINE_AA);
      if (p.surface_hit || p.plane_hit_m) {
        cv::drawMarker(img, Scaled(b, s), cv::Scalar(255, 0, 255), cv::MARKER_TILTED_CROSS, 12, 2, cv::LINE_AA);
        if (p.surface_hit && p.surface_hit->region_id > 0) {
          Label(img, "region " + std::to_string(p.surface_hit->region_id), Scaled(b, s) + cv::Point(6, -6),
                cv::Scalar(255, 0, 255), 0.4);
        }
      }
    }
    char text[128];
    const std::string id_text = r.tracked ? (hr.track_id > 0 ? "#" + std::to_string(hr.track_id) : "new") : "h" + std::to_string(h.id);
    std::snprintf(text, sizeof text, "%s %s %.2f f%d", id_text.c_str(), h.gesture.empty() ? "-" : h.gesture.c_str(),
                  h.gesture_confidence, h.finger_count);
    Label(img, text, cv::Point(h.bbox_px.x * s, h.bbox_px.y * s - 4), col);
  }
}

/// Held objects: the mask's outline, the centre, and "category confidence distance" above it.
void DrawObjects(cv::Mat& img, const FrameResult& r, int s) {
  const cv::Scalar col(255, 160, 0);
  for (const ObjectResult& o : r.objects) {
    const DetectedObject& d = o.object;
    if (d.mask.empty()) continue;
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(d.mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE, d.bbox_px.tl());
    for (std::vector<cv::Point>& c : contours) {
      for (cv::Point& p : c) p = Scaled(p, s);
    }
    cv::polylines(img, contours, true, col, 2, cv::LINE_AA);
    cv::drawMarker(img, Scaled(d.center_px, s), col, cv::MARKER_CROSS, 10, 2, cv::LINE_AA);
    char text[96];
    std::snprintf(text, sizeof text, "%s %.2f %.2f m", d.category.empty() ? "object" : d.category.c_str(),
                  d.confidence, d.distance_m);
    Label(img, text, cv::Point(d.bbox_px.x * s, (d.bbox_px.y + d.bbox_px.height) * s + 14), col, 0.45);
  }
}

}  // namespace

cv::Scalar IdColor(int id) {
  // Golden-angle hues: neighbouring ids get far-apart colours.
  const double hue = std::fmod(37.0 + 137.508 * std::max(0, id), 360.0);
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar(hue / 2.0, 200, 255));
  cv::Mat bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return cv::Scalar(c[0], c[1], c[2]);
}

namespace {

/// The skeleton of each person: bones between found joints, a dot per joint (brighter = more
/// confident) and the upper-body detection.
void DrawSkeletons(cv::Mat& img, const FrameResult& r, int s) {
  using J = BodyJoint;
  static constexpr std::pair<J, J> kBones[] = {
      {J::kHead, J::kNeck},          {J::kNeck, J::kLeftShoulder},      {J::kNeck, J::kRightShoulder},
      {J::kNeck, J::kTorso},         {J::kLeftShoulder, J::kLeftElbow}, {J::kRightShoulder, J::kRightElbow},
      {J::kLeftElbow, J::kLeftWrist}, {J::kRightElbow, J::kRightWrist}, {J::kLeftWrist, J::kLeftHand},
      {J::kRightWrist, J::kRightHand}};
  const auto at = [s](const JointEstimate& e) {
    return cv::Point(static_cast<int>(std::lround(e.px.x * s)), static_cast<int>(std::lround(e.px.y * s)));
  };
  for (const PersonSummary& p : r.people) {
    if (!p.skeleton) continue;
    const Skeleton& sk = *p.skeleton;
    const cv::Scalar colour = IdColor(100 + p.id);
    for (const auto& [a, b] : kBones) {
      if (sk[a].found() && sk[b].found()) cv::line(img, at(sk[a]), at(sk[b]), colour, 2, cv::LINE_AA);
    }
    for (BodyJoint j : AllBodyJoints()) {
      const JointEstimate& e = sk[j];
      if (!e.found()) continue;
      const double c = std::clamp(e.confidence, 0.0, 1.0);
      cv::circle(img, at(e), 3, cv::Scalar(255 * c, 255 * c, 255), cv::FILLED, cv::LINE_AA);
    }
    if (sk.upper_body_detected && !sk.upper_body_px.empty()) {
      const cv::Rect b(sk.upper_body_px.x * s, sk.upper_body_px.y * s, sk.upper_body_px.width * s,
                       sk.upper_body_px.height * s);
      cv::rectangle(img, b, colour, 1, cv::LINE_4);
    }
  }
}

}  // namespace

cv::Mat RenderOverlay(const RgbdFrame& frame, const FrameResult& r, const OverlayOptions& o) {
  if (frame.depth.empty() || frame.depth.type() != CV_16UC1 || frame.depth.size() != frame.calibration.depth.size()) {
    throw InvalidArgument("RenderOverlay: the frame's depth must be CV_16UC1 at the calibration's depth size");
  }
  if (o.scale < 1 || o.scale > 4) throw InvalidArgument("RenderOverlay: scale must be 1..4");
  const int s = o.scale;
  const cv::Mat depth8 = DepthTo8(frame.depth, frame.depth_unit_m, o.min_depth_m, o.max_depth_m);

  cv::Mat left;
  if (!r.registered_color.empty()) {
    left = r.registered_color.clone();
  } else if (frame.has_color() && frame.depth_unit_m > 0) {
    left = ColorAtDepth(frame.depth, frame.color, frame.calibration);
  } else {
    cv::cvtColor(depth8, left, cv::COLOR_GRAY2BGR);
  }
  cv::Mat right;
  cv::applyColorMap(depth8, right, cv::COLORMAP_TURBO);
  right.setTo(cv::Scalar(0, 0, 0), depth8 == 0);
  if (s > 1) {
    cv::resize(left, left, left.size() * s, 0, 0, cv::INTER_NEAREST);
    cv::resize(right, right, right.size() * s, 0, 0, cv::INTER_NEAREST);
  }
  DrawSkeletons(left, r, s);
  DrawSkeletons(right, r, s);
  if (o.people) {
    for (const PersonSummary& p : r.people) {
      const cv::Rect b(p.bbox_px.x * s, p.bbox_px.y * s, p.bbox_px.width * s, p.bbox_px.height * s);
      for (cv::Mat* img : {&left, &right}) cv::rectangle(*img, b, cv::Scalar(180, 180, 180), 1);
      char text[64];
      std::snprintf(text, sizeof text, "person %d %.2f m", p.id, p.distance_m);
      Label(left, text, b.tl() + cv::Point(2, 14), cv::Scalar(220, 220, 220), 0.4);
    }
  }
  DrawHands(left, frame, r, o, true);
  DrawHands(right, frame, r, o, false);
  DrawObjects(left, r, s);
  DrawObjects(right, r, s);

  int y = 16;
  if (o.timings) {
    char text[96];
    std::snprintf(text, sizeof text, "frame %d  %.2f ms  %zu hand%s", r.frame, r.timing_ms.total, r.hands.size(),
                  r.hands.size() == 1 ? "" : "s");
    if (!r.objects.empty()) {
      const size_t used = std::strlen(text);
      std::snprintf(text + used, sizeof text - used, "  %zu object%s", r.objects.size(), r.objects.size() == 1 ? "" : "s");
    }
    Label(left, text, cv::Point(4, y), cv::Scalar(255, 255, 255));
    y += 18;
  }
  for (const TrackEvent& e : r.events) {
    if (e.type == "track_start" || e.type == "track_end") continue;
    std::string text = e.type + " #" + std::to_string(e.track_id);
    if (!e.gesture.empty()) text += " " + e.gesture;
    Label(left, text, cv::Point(4, y), cv::Scalar(0, 255, 255));
    y += 18;
  }
  if (!o.depth_panel) return left;
  cv::Mat both;
  cv::hconcat(left, right, both);
  return both;
}

}  // namespace rgbdhand
