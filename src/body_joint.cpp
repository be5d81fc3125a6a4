#include "rgbdhand/body_joint.h"

namespace rgbdhand {

namespace {
constexpr std::array<std::string_view, kBodyJointCount> kNames = {
    "head",        "neck",       "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist",  "right_wrist", "left_hand",    "right_hand",     "torso"};
}  // namespace

std::string ToString(BodyJoint joint) {
  const auto i = static_cast<size_t>(joint);
  return i < kNames.size() ? std::string(kNames[i]) : std::string("unknown");
}

std::optional<BodyJoint> BodyJointFromString(std::string_view name) {
  for (size_t i = 0; i < kNames.size(); ++i)
    if (kNames[i] == name) return static_cast<BodyJoint>(i);
  return std::nullopt;
}

std::array<BodyJoint, kBodyJointCount> AllBodyJoints() {
  std::array<BodyJoint, kBodyJointCount> all{};
  for (int i = 0; i < kBodyJointCount; ++i) all[static_cast<size_t>(i)] = static_cast<BodyJoint>(i);
  return all;
}

}  // namespace rgbdhand
