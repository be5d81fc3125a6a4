// `rgbdhand run` JSON lines (frame_result_json.h; schema in docs/run.md).

#include "rgbdhand/frame_result_json.h"

#include <algorithm>
#include <cmath>
#include <map>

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
  j["color_refined"] = p.ray.color_refined;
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

/// {name: {px, m, confidence}} for every joint (px and m null when not found).
Json JointsObject(const Skeleton& s, int m) {
  Json j = Json::object();
  for (BodyJoint joint : AllBodyJoints()) {
    const JointEstimate& e = s[joint];
    j[ToString(joint)] = {{"px", e.found() ? Pt(e.px, 1) : Json(nullptr)},
                          {"m", e.found() ? Pt3(e.m, m) : Json(nullptr)},
                          {"confidence", Num(e.confidence, 3)}};
  }
  return j;
}

}  // namespace

std::string FrameResultToJson(const FrameResult& r, const FrameJsonOptions& o) {
  const int m = o.hand.decimals + 3;
  Json j;
  j["frame"] = r.frame;
  j["timestamp_us"] = r.timestamp_us;
  // People: "id" is the stable person track id when people are tracked, else the frame-local one
  // ("label"); the hands' person_id follows the same choice.
  const bool people_tracked = std::any_of(r.people.begin(), r.people.end(), [](const PersonSummary& p) { return p.track_id > 0; });
  std::map<int, int> person_id_of_label;
  for (const PersonSummary& p : r.people) person_id_of_label[p.id] = people_tracked ? p.track_id : p.id;
  Json people = Json::array();
  for (const PersonSummary& p : r.people) {
    people.push_back({{"id", person_id_of_label[p.id]},
                      {"label", p.id},
                      {"bbox_px", {p.bbox_px.x, p.bbox_px.y, p.bbox_px.width, p.bbox_px.height}},
                      {"distance_m", Num(p.distance_m, m)},
                      {"hand_ids", p.hand_ids}});
    if (p.skeleton) {
      people.back()["upper_body"] = p.skeleton->upper_body_detected;
      people.back()["confidence"] = Num(p.skeleton->confidence, 3);
      people.back()["joints"] = JointsObject(*p.skeleton, m);
    }
  }
  j["people"] = std::move(people);
  Json hands = Json::array();
  for (const HandResult& hr : r.hands) {
    HandJsonOptions hand_options = o.hand;
    hand_options.recognition = true;  // the run schema always has the recognition fields
    Json out = internal::HandObject(hr.hand, hand_options, r.tracked ? hr.track_id : hr.hand.id);
    out["label"] = hr.hand.id;
    if (people_tracked) {
      const auto it = person_id_of_label.find(hr.hand.person_id);
      out["person_id"] = it != person_id_of_label.end() ? it->second : 0;
    }
    out["frame_gesture"] = hr.frame_gesture;
    out["pointing"] = hr.pointing ? PointingObject(*hr.pointing, m) : Json(nullptr);
    if (hr.arm) {
      // The skeleton's second pointing cue: the elbow-to-hand direction, next to the finger ray.
      const cv::Vec3d& d = hr.arm->arm_direction;
      out["side"] = ToString(hr.arm->side);
      out["arm_dir"] = std::isfinite(d[0]) ? Json::array({Num(d[0], 6), Num(d[1], 6), Num(d[2], 6)}) : Json(nullptr);
      if (hr.pointing) out["pointing"]["arm_dir"] = out["arm_dir"];
    }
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
                      {"objects", Num(t.objects, 3)},           {"skeleton", Num(t.skeleton, 3)},
                      {"tracking", Num(t.tracking, 3)},         {"total", Num(t.total, 3)}};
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
