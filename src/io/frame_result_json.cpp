// `rgbdhand run` JSON lines (frame_result_json.h; schema in docs/run.md).

#include "rgbdhand/frame_result_json.h"

#include "io/hand_json_internal.h"
#include "rgbdhand/tracking_json.h"

namespace rgbdhand {
namespace {

using internal::Json;
using internal::Num;
using internal::Pt;
using internal::Pt3;

Json PointingObject(const PointingResult& p, int m) {
  Json j;
  j["method"] = ToString(p.ray.method);
  j["origin_m"] = Pt3(p.ray.origin_m, m);
  j["dir"] = Json::array({Num(p.ray.direction[0], 6), Num(p.ray.direction[1], 6), Num(p.ray.direction[2], 6)});
  j["tip_px"] = Pt(p.ray.tip_px, 2);
  if (p.surface_hit) {
    j["hit_m"] = Pt3(p.surface_hit->point_m, m);
  } else if (p.plane_hit_m) {
    j["hit_m"] = Pt3(*p.plane_hit_m, m);
  } else {
    j["hit_m"] = nullptr;
  }
  j["plane_hit_m"] = p.plane_hit_m ? Pt3(*p.plane_hit_m, m) : Json(nullptr);
  j["surface_hit_m"] = p.surface_hit ? Pt3(p.surface_hit->point_m, m) : Json(nullptr);
  j["region_id"] = p.surface_hit ? p.surface_hit->region_id : -1;
  return j;
}

Json EventsArray(const std::vector<TrackEvent>& events) {
  Json a = Json::array();
  for (const TrackEvent& e : events) a.push_back(Json(TrackEventToJson(e)));
  return a;
}

Json ObjectsArray(const FrameResult& r, int m) {
  Json a = Json::array();
  for (const ObjectResult& o : r.objects) {
    const DetectedObject& d = o.object;
    a.push_back({{"category", d.category.empty() ? Json(nullptr) : Json(d.category)},
                 {"confidence", Num(d.confidence, 3)},
                 {"center_m", Pt3(d.center_m, m)},
                 {"distance_m", Num(d.distance_m, m)},
                 {"hand_id", r.tracked ? o.hand_track_id : d.hand_id},
                 {"hand_label", d.hand_id},
                 {"center_px", Pt(d.center_px, 2)},
                 {"bbox_px", {d.bbox_px.x, d.bbox_px.y, d.bbox_px.width, d.bbox_px.height}},
                 {"area_px", d.area_px}});
  }
  return a;
}

}  // namespace

std::string FrameResultToJson(const FrameResult& r, const FrameJsonOptions& o) {
  const int m = o.hand.decimals + 3;
  Json j;
  j["frame"] = r.frame;
  j["timestamp_us"] = r.timestamp_us;
  Json people = Json::array();
  for (const PersonSummary& p : r.people) {
    people.push_back({{"id", p.id},
                      {"bbox_px", {p.bbox_px.x, p.bbox_px.y, p.bbox_px.width, p.bbox_px.height}},
                      {"distance_m", Num(p.distance_m, m)},
                      {"hand_ids", p.hand_ids}});
  }
  j["people"] = std::move(people);
  Json hands = Json::array();
  for (const HandResult& hr : r.hands) {
    HandJsonOptions hand_options = o.hand;
    hand_options.recognition = true;  // the run schema always has the recognition fields
    Json out = internal::HandObject(hr.hand, hand_options, r.tracked ? hr.track_id : hr.hand.id);
    out["label"] = hr.hand.id;
    out["frame_gesture"] = hr.frame_gesture;
    out["pointing"] = hr.pointing ? PointingObject(*hr.pointing, m) : Json(nullptr);
    hands.push_back(std::move(out));
  }
  j["hands"] = std::move(hands);
  j["objects"] = ObjectsArray(r, m);
  j["events"] = EventsArray(r.events);
  if (o.tracks) {
    j["tracks"] = Json::array();
    for (const TrackState& t : r.tracks) j["tracks"].push_back(Json(TrackStateToJson(t)));
  }
  if (!r.warnings.empty()) j["warnings"] = r.warnings;
  if (o.timings) {
    const StageTimings& t = r.timing_ms;
    j["timing_ms"] = {{"hole_filling", Num(t.hole_filling, 3)}, {"registration", Num(t.registration, 3)},
                      {"skin", Num(t.skin, 3)},                 {"people", Num(t.people, 3)},
                      {"hands", Num(t.hands, 3)},               {"features", Num(t.features, 3)},
                      {"classification", Num(t.classification, 3)}, {"pointing", Num(t.pointing, 3)},
                      {"objects", Num(t.objects, 3)},           {"tracking", Num(t.tracking, 3)},         {"total", Num(t.total, 3)}};
  }
  return j.dump();
}

std::string EventsToJsonLine(int frame, int64_t timestamp_us, const std::vector<TrackEvent>& events) {
  Json j;
  j["frame"] = frame;
  j["timestamp_us"] = timestamp_us;
  j["people"] = Json::array();
  j["hands"] = Json::array();
  j["objects"] = Json::array();
  j["events"] = EventsArray(events);
  j["end_of_stream"] = true;
  return j.dump();
}

}  // namespace rgbdhand
