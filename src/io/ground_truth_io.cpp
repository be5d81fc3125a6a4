#include "rgbdhand/ground_truth_io.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "rgbdhand/error.h"

namespace rgbdhand {

namespace {

using nlohmann::json;

/// v rounded to 1/scale; dividing by the integer scale gives the double nearest to the decimal,
/// which nlohmann-json then prints in its shortest form (0.565135, not 0.5651349999999999).
double Round(double v, double scale) { return std::round(v * scale) / scale; }

json Vec(const cv::Vec3d& v, double step) {
  return json::array({Round(v[0], step), Round(v[1], step), Round(v[2], step)});
}

json Pixel(const PixelRc& p) {
  return json{{"row", Round(p.row, 1e3)}, {"col", Round(p.col, 1e3)}};
}

constexpr double kMetreStep = 1e6;  // micrometres
constexpr double kUnitStep = 1e6;

/// Field access with messages that name the path of the field.
const json& Field(const json& j, const char* key, const std::string& where) {
  if (!j.is_object()) throw InvalidArgument("GroundTruthFromJson: " + where + " must be an object");
  const auto it = j.find(key);
  if (it == j.end())
    throw InvalidArgument("GroundTruthFromJson: missing field " + where + "." + key);
  return *it;
}

template <class T>
T Get(const json& j, const char* key, const std::string& where) {
  const json& v = Field(j, key, where);
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    // nlohmann-json converts a float (3.5e23) to an integer by a plain cast, which is undefined
    // behaviour out of range; so integers must be written as integers, and fit (fuzzing, issue 10).
    const bool fits = v.is_number_integer() &&
                      (v.is_number_unsigned() ? v.get<uint64_t>() <= uint64_t(std::numeric_limits<T>::max())
                                              : v.get<int64_t>() >= int64_t(std::numeric_limits<T>::min()) &&
                                                    v.get<int64_t>() <= int64_t(std::numeric_limits<T>::max()));
    if (!fits) {
      throw InvalidArgument("GroundTruthFromJson: field " + where + "." + key + " must be a whole number in " +
                            std::to_string(std::numeric_limits<T>::min()) + ".." +
                            std::to_string(std::numeric_limits<T>::max()));
    }
  }
  try {
    return v.get<T>();
  } catch (const json::exception&) {
    throw InvalidArgument("GroundTruthFromJson: field " + where + "." + key +
                          " has the wrong type");
  }
}

cv::Vec3d GetVec(const json& j, const char* key, const std::string& where) {
  const json& v = Field(j, key, where);
  if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() ||
      !v[2].is_number()) {
    throw InvalidArgument("GroundTruthFromJson: field " + where + "." + key +
                          " must be an array of 3 numbers");
  }
  return {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
}

PixelRc GetPixel(const json& j, const char* key, const std::string& where) {
  const json& v = Field(j, key, where);
  const std::string w = where + "." + key;
  return {Get<double>(v, "row", w), Get<double>(v, "col", w)};
}

}  // namespace

std::string GroundTruthToJson(const FrameGroundTruth& gt) {
  json people = json::array();
  for (const PersonGroundTruth& p : gt.people) {
    json joints = json::object();
    for (BodyJoint b : AllBodyJoints()) {
      const JointGroundTruth& t = p.joints[static_cast<int>(b)];
      joints[ToString(b)] = {
          {"m", Vec(t.position_m, kMetreStep)}, {"px", Pixel(t.pixel)}, {"visible", t.visible}};
    }
    people.push_back({{"id", p.id},
                      {"skin_tone", Round(p.skin_tone, 1e4)},
                      {"feet_m", Vec(p.feet_m, kMetreStep)},
                      {"mask_area_px", p.mask_area_px},
                      {"joints", joints}});
  }
  json hands = json::array();
  for (const HandGroundTruth& h : gt.hands) {
    json extended = json::array();
    for (Finger f : h.extended_fingers) extended.push_back(ToString(f));
    json tips = json::array();
    for (const FingertipGroundTruth& t : h.fingertips) {
      tips.push_back({{"finger", ToString(t.finger)},
                      {"position_m", Vec(t.position_m, kMetreStep)},
                      {"pixel", Pixel(t.pixel)},
                      {"tip_m", Vec(t.tip_m, kMetreStep)},
                      {"extended", t.extended},
                      {"visible", t.visible}});
    }
    json hand = {
        {"id", h.id},
        {"person_id", h.person_id},
        {"side", ToString(h.side)},
        {"gesture", ToString(h.gesture)},
        {"in_transition", h.in_transition},
        {"extended_fingers", extended},
        {"palm_center",
         {{"position_m", Vec(h.palm_center_m, kMetreStep)}, {"pixel", Pixel(h.palm_center_px)}}},
        {"fingertips", tips},
        {"mask_area_px", h.mask_area_px}};
    if (h.pointing_ray) {
      hand["pointing_ray"] = {{"origin_m", Vec(h.pointing_ray->origin_m, kMetreStep)},
                              {"direction", Vec(h.pointing_ray->direction, kUnitStep)}};
    } else {
      hand["pointing_ray"] = nullptr;
    }
    hands.push_back(hand);
  }
  json j = {{"frame", gt.frame},
            {"timestamp_us", gt.timestamp_us},
            {"color_timestamp_us", gt.color_timestamp_us},
            {"hand_mask", gt.hand_mask},
            {"hand_mask_color", gt.hand_mask_color},
            {"person_mask", gt.person_mask},
            {"person_mask_color", gt.person_mask_color},
            {"people", people},
            {"hands", hands}};
  // Object fields only when there is something to say, so recordings without objects keep the
  // exact bytes they had before objects existed.
  if (!gt.object_mask.empty() || !gt.object_mask_color.empty()) {
    j["object_mask"] = gt.object_mask;
    j["object_mask_color"] = gt.object_mask_color;
  }
  if (!gt.objects.empty() || !gt.object_mask.empty()) {
    json objects = json::array();
    for (const ObjectGroundTruth& o : gt.objects) {
      objects.push_back({{"id", o.id},
                         {"category", ToString(o.category)},
                         {"hand_id", o.hand_id},
                         {"center_m", Vec(o.center_m, kMetreStep)},
                         {"center_px", Pixel(o.center_px)},
                         {"distance_m", Round(o.distance_m, kMetreStep)},
                         {"size_m", Vec(o.size_m, kMetreStep)},
                         {"mask_area_px", o.mask_area_px}});
    }
    j["objects"] = objects;
  }
  return j.dump();
}

FrameGroundTruth GroundTruthFromJson(const std::string& line) {
  json j;
  try {
    j = json::parse(line);
  } catch (const json::exception& e) {
    throw InvalidArgument(std::string("GroundTruthFromJson: not valid JSON: ") + e.what());
  }
  const std::string root = "frame";
  FrameGroundTruth gt;
  gt.frame = Get<int>(j, "frame", root);
  gt.timestamp_us = Get<int64_t>(j, "timestamp_us", root);
  gt.color_timestamp_us = Get<int64_t>(j, "color_timestamp_us", root);
  gt.hand_mask = Get<std::string>(j, "hand_mask", root);
  gt.hand_mask_color = Get<std::string>(j, "hand_mask_color", root);
  gt.person_mask = Get<std::string>(j, "person_mask", root);
  gt.person_mask_color = Get<std::string>(j, "person_mask_color", root);
  const json& people = Field(j, "people", root);
  if (!people.is_array())
    throw InvalidArgument("GroundTruthFromJson: field frame.people must be an array");
  for (size_t i = 0; i < people.size(); ++i) {
    const json& pj = people[i];
    const std::string w = "people[" + std::to_string(i) + "]";
    PersonGroundTruth p;
    p.id = Get<int>(pj, "id", w);
    p.skin_tone = Get<double>(pj, "skin_tone", w);
    // Body fields are optional (files written before issue 11); when present they are as strict as
    // the rest, and "joints" holds all eleven.
    if (pj.contains("feet_m")) p.feet_m = GetVec(pj, "feet_m", w);
    if (pj.contains("mask_area_px")) p.mask_area_px = Get<int>(pj, "mask_area_px", w);
    const auto joints = pj.find("joints");
    if (joints != pj.end()) {
      if (!joints->is_object() || joints->size() != kBodyJointCount) {
        throw InvalidArgument("GroundTruthFromJson: field " + w +
                              ".joints must be an object of the " +
                              std::to_string(kBodyJointCount) + " body joints");
      }
      for (BodyJoint b : AllBodyJoints()) {
        const std::string name = ToString(b);
        const std::string jw = w + ".joints." + name;
        const json& t = Field(*joints, name.c_str(), w + ".joints");
        JointGroundTruth& g = p.joints[static_cast<int>(b)];
        g.position_m = GetVec(t, "m", jw);
        g.pixel = GetPixel(t, "px", jw);
        g.visible = Get<bool>(t, "visible", jw);
      }
    }
    gt.people.push_back(p);
  }
  const json& hands = Field(j, "hands", root);
  if (!hands.is_array())
    throw InvalidArgument("GroundTruthFromJson: field frame.hands must be an array");
  for (size_t i = 0; i < hands.size(); ++i) {
    const json& hj = hands[i];
    const std::string w = "hands[" + std::to_string(i) + "]";
    HandGroundTruth h;
    h.id = Get<int>(hj, "id", w);
    h.person_id = Get<int>(hj, "person_id", w);
    const auto side = HandSideFromString(Get<std::string>(hj, "side", w));
    if (!side) throw InvalidArgument("GroundTruthFromJson: " + w + ".side must be left or right");
    h.side = *side;
    const auto gesture = GestureFromString(Get<std::string>(hj, "gesture", w));
    if (!gesture)
      throw InvalidArgument("GroundTruthFromJson: " + w + ".gesture is not a known gesture");
    h.gesture = *gesture;
    h.in_transition = Get<bool>(hj, "in_transition", w);
    const json& ext = Field(hj, "extended_fingers", w);
    if (!ext.is_array())
      throw InvalidArgument("GroundTruthFromJson: " + w + ".extended_fingers must be an array");
    for (const json& e : ext) {
      const auto f = e.is_string() ? FingerFromString(e.get<std::string>()) : std::nullopt;
      if (!f)
        throw InvalidArgument("GroundTruthFromJson: " + w +
                              ".extended_fingers holds an unknown finger");
      h.extended_fingers.push_back(*f);
    }
    const json& palm = Field(hj, "palm_center", w);
    h.palm_center_m = GetVec(palm, "position_m", w + ".palm_center");
    h.palm_center_px = GetPixel(palm, "pixel", w + ".palm_center");
    const json& tips = Field(hj, "fingertips", w);
    if (!tips.is_array() || tips.size() != kFingerCount) {
      throw InvalidArgument("GroundTruthFromJson: " + w + ".fingertips must be an array of 5");
    }
    for (int f = 0; f < kFingerCount; ++f) {
      const std::string tw = w + ".fingertips[" + std::to_string(f) + "]";
      FingertipGroundTruth& t = h.fingertips[f];
      const auto finger = FingerFromString(Get<std::string>(tips[f], "finger", tw));
      if (!finger)
        throw InvalidArgument("GroundTruthFromJson: " + tw + ".finger is not a known finger");
      t.finger = *finger;
      t.position_m = GetVec(tips[f], "position_m", tw);
      t.pixel = GetPixel(tips[f], "pixel", tw);
      t.tip_m = GetVec(tips[f], "tip_m", tw);
      t.extended = Get<bool>(tips[f], "extended", tw);
      t.visible = Get<bool>(tips[f], "visible", tw);
    }
    const auto ray = hj.find("pointing_ray");
    if (ray != hj.end() && !ray->is_null()) {
      h.pointing_ray = PointingRay{GetVec(*ray, "origin_m", w + ".pointing_ray"),
                                   GetVec(*ray, "direction", w + ".pointing_ray")};
    }
    h.mask_area_px = Get<int>(hj, "mask_area_px", w);
    gt.hands.push_back(h);
  }
  // Object fields are optional (recordings without objects, and those written before issue 9);
  // when present they are as strict as the rest.
  if (j.contains("object_mask")) gt.object_mask = Get<std::string>(j, "object_mask", root);
  if (j.contains("object_mask_color"))
    gt.object_mask_color = Get<std::string>(j, "object_mask_color", root);
  const auto objects = j.find("objects");
  if (objects != j.end()) {
    if (!objects->is_array())
      throw InvalidArgument("GroundTruthFromJson: field frame.objects must be an array");
    for (size_t i = 0; i < objects->size(); ++i) {
      const json& oj = (*objects)[i];
      const std::string w = "objects[" + std::to_string(i) + "]";
      ObjectGroundTruth o;
      o.id = Get<int>(oj, "id", w);
      const auto category = ObjectCategoryFromString(Get<std::string>(oj, "category", w));
      if (!category) {
        throw InvalidArgument("GroundTruthFromJson: " + w +
                              ".category is not a known category (known: " +
                              ObjectCategoryNames() + ")");
      }
      o.category = *category;
      o.hand_id = Get<int>(oj, "hand_id", w);
      o.center_m = GetVec(oj, "center_m", w);
      o.center_px = GetPixel(oj, "center_px", w);
      o.distance_m = Get<double>(oj, "distance_m", w);
      o.size_m = GetVec(oj, "size_m", w);
      o.mask_area_px = Get<int>(oj, "mask_area_px", w);
      gt.objects.push_back(o);
    }
  }
  return gt;
}

}  // namespace rgbdhand
