#pragma once

/// \file body_joint.h
/// The upper-body joints of a person (issue 11), shared by the synthetic ground truth
/// (ground_truth.h) and the skeleton estimator (skeleton.h). "Left" and "right" are the person's own:
/// a person facing the camera has their left on the camera's +x side.

#include <array>
#include <optional>
#include <string>
#include <string_view>

namespace rgbdhand {

enum class BodyJoint {
  kHead,           ///< Centre of the head.
  kNeck,           ///< Base of the neck, between the shoulders.
  kLeftShoulder,   ///< Shoulder joint centres (inside the body, not on its surface).
  kRightShoulder,
  kLeftElbow,
  kRightElbow,
  kLeftWrist,
  kRightWrist,
  kLeftHand,       ///< Palm centre (raised hand) or centre of the closed hanging hand.
  kRightHand,
  kTorso,          ///< Centre of the torso (chest).
};
inline constexpr int kBodyJointCount = 11;

/// head, neck, left_shoulder, right_shoulder, left_elbow, right_elbow, left_wrist, right_wrist,
/// left_hand, right_hand, torso
std::string ToString(BodyJoint joint);
std::optional<BodyJoint> BodyJointFromString(std::string_view name);
/// The eleven, in enum order.
std::array<BodyJoint, kBodyJointCount> AllBodyJoints();

}  // namespace rgbdhand
