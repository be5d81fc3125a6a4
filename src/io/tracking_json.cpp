// The tracker's output as JSON (tracking_json.h).

#include "rgbdhand/tracking_json.h"

#include <cmath>

namespace rgbdhand {
namespace {

using Json = nlohmann::ordered_json;

constexpr int kMetreDecimals = 6;
constexpr int kPixelDecimals = 3;
constexpr int kVelocityDecimals = 4;

Json Num(double v, int decimals) {
  if (!std::isfinite(v)) return Json(nullptr);
  const double scale = std::pow(10.0, decimals);
  return Json(std::round(v * scale) / scale);
}
Json Pt3(double x, double y, double z, int dec) { return Json::array({Num(x, dec), Num(y, dec), Num(z, dec)}); }
Json Pt3(const cv::Point3d& p, int dec) { return Pt3(p.x, p.y, p.z, dec); }

}  // namespace

Json TrackEventToJson(const TrackEvent& e) {
  Json j;
  j["type"] = e.type;
  j["track_id"] = e.track_id;
  j["frame"] = e.frame;
  j["timestamp_us"] = e.timestamp_us;
  j["position_m"] = Pt3(e.position_m, kMetreDecimals);
  if (e.type == "gesture_start" || e.type == "gesture_end" || e.type == "point_at") j["gesture"] = e.gesture;
  if (e.type == "point_at") {
    j["target"] = e.target;
    j["target_m"] = e.target_m ? Pt3(*e.target_m, kMetreDecimals) : Json(nullptr);
    j["region_id"] = e.region_id;
  }
  return j;
}

Json TrackStateToJson(const TrackState& t) {
  Json j;
  j["id"] = t.id;
  j["confirmed"] = t.confirmed;
  j["coasting"] = t.coasting;
  j["position_m"] = Pt3(t.position_m, kMetreDecimals);
  j["velocity_mps"] = Pt3(t.velocity_mps[0], t.velocity_mps[1], t.velocity_mps[2], kVelocityDecimals);
  j["position_sigma_m"] = Num(t.position_sigma_m, kMetreDecimals);
  j["position_px"] = Json::array({Num(t.position_px.x, kPixelDecimals), Num(t.position_px.y, kPixelDecimals)});
  j["hits"] = t.hits;
  j["missed"] = t.missed;
  j["age"] = t.age;
  j["person_id"] = t.person_id;
  j["gesture"] = t.gesture;
  j["gesture_confidence"] = Num(t.gesture_confidence, 4);
  j["finger_count"] = t.finger_count;
  j["detection_index"] = t.detection_index;
  return j;
}

Json TrackerUpdateToJson(const TrackerUpdate& u, bool confirmed_only) {
  Json j;
  j["frame"] = u.frame;
  j["timestamp_us"] = u.timestamp_us;
  j["dt_s"] = Num(u.dt_s, kMetreDecimals);
  j["dt_nominal"] = u.dt_nominal;
  j["frames_elapsed"] = u.frames_elapsed;
  j["detection_track_ids"] = u.detection_track_ids;
  Json tracks = Json::array();
  for (const TrackState& t : u.tracks) {
    if (!confirmed_only || t.confirmed) tracks.push_back(TrackStateToJson(t));
  }
  j["tracks"] = std::move(tracks);
  Json events = Json::array();
  for (const TrackEvent& e : u.events) events.push_back(TrackEventToJson(e));
  j["events"] = std::move(events);
  return j;
}

std::string TrackEventToJsonLine(const TrackEvent& event) { return TrackEventToJson(event).dump(); }

std::string TrackerUpdateToJsonLine(const TrackerUpdate& update, bool confirmed_only) {
  return TrackerUpdateToJson(update, confirmed_only).dump();
}

}  // namespace rgbdhand
