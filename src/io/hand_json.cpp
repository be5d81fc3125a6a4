// Hands as JSON (hand_json.h).

#include "rgbdhand/hand_json.h"

#include <cmath>

#include "io/hand_json_internal.h"

namespace rgbdhand::internal {

Json Num(double v, int decimals) {
  if (!std::isfinite(v)) return Json(nullptr);
  const double scale = std::pow(10.0, decimals);
  return Json(std::round(v * scale) / scale);
}
Json Pt(const cv::Point2d& p, int dec) { return Json::array({Num(p.x, dec), Num(p.y, dec)}); }
Json Pt3(const cv::Point3d& p, int dec) { return Json::array({Num(p.x, dec), Num(p.y, dec), Num(p.z, dec)}); }

Json HandObject(const HandObservation& h, const HandJsonOptions& o, std::optional<int> id) {
  const int px = o.decimals, m = o.decimals + 3;
  Json j;
  j["id"] = id.value_or(h.id);
  j["person_id"] = h.person_id;
  j["bbox_px"] = Json::array({h.bbox_px.x, h.bbox_px.y, h.bbox_px.width, h.bbox_px.height});
  j["palm_center_px"] = Pt(h.palm_center_px, px);
  j["palm_center_m"] = h.metric ? Pt3(h.palm_center_m, m) : Json(nullptr);
  j["palm_radius_px"] = Num(h.palm_radius_px, px);
  j["palm_radius_m"] = h.metric ? Num(h.palm_radius_m, m) : Json(nullptr);
  j["mean_depth_m"] = h.metric ? Num(h.mean_depth_m, m) : Json(nullptr);
  j["mean_depth_units"] = Num(h.mean_depth_units, px);
  j["area_px"] = h.area_px;
  j["area_m2"] = h.metric ? Num(h.area_m2, m + 3) : Json(nullptr);
  j["wrist"] = {{"found", h.wrist_found}, {"a", Pt(h.wrist_a_px, px)}, {"b", Pt(h.wrist_b_px, px)}};
  j["axis_dir"] = Pt(h.axis_dir, 6);
  j["palm_center_dt_px"] = Pt(h.palm_center_dt_px, px);
  j["palm_center_erosion_px"] = Pt(h.palm_center_erosion_px, px);
  if (o.contour) {
    Json c = Json::array();
    for (const cv::Point& p : h.contour) c.push_back(Json::array({p.x, p.y}));
    j["contour"] = std::move(c);
  }
  if (o.recognition || !h.fingertips.empty() || h.finger_count > 0 || !h.gesture.empty()) {
    j["finger_count"] = h.finger_count;
    Json tips = Json::array();
    for (const Fingertip& t : h.fingertips) {
      tips.push_back({{"px", Pt(t.px, px)},
                      {"m", h.metric ? Pt3(t.m, m) : Json(nullptr)},
                      {"angle_deg", Num(t.angle_deg, 2)},
                      {"length", Num(t.length, 3)},
                      {"clipped", t.clipped}});
    }
    j["fingertips"] = std::move(tips);
    j["gesture"] = h.gesture;
    j["gesture_confidence"] = Num(h.gesture_confidence, 4);
  }
  return j;
}

}  // namespace rgbdhand::internal

namespace rgbdhand {

using internal::HandObject;
using internal::Json;

std::string HandToJson(const HandObservation& hand, const HandJsonOptions& options) {
  return HandObject(hand, options).dump();
}

std::string FrameHandsToJson(int frame, int64_t timestamp_us, const std::vector<HandObservation>& hands,
                             const HandJsonOptions& options) {
  Json j;
  j["frame"] = frame;
  j["timestamp_us"] = timestamp_us;
  j["hands"] = Json::array();
  for (const HandObservation& h : hands) j["hands"].push_back(HandObject(h, options));
  return j.dump();
}

}  // namespace rgbdhand
