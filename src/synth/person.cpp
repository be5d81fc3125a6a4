#include <algorithm>
#include <cmath>

#include "rgbdhand/error.h"
#include "rgbdhand/synth.h"

namespace rgbdhand {

namespace {

/// Body measurements of a 1.75 m adult, metres; heights above the floor.
struct Body {
  double hip_height = 0.92, ankle_height = 0.08, hip_half_width = 0.09, leg_radius = 0.075;
  double pelvis_height = 0.97;
  cv::Vec3d pelvis_semi{0.17, 0.10, 0.11};
  double torso_height = 1.25;
  cv::Vec3d torso_semi{0.19, 0.29, 0.12};
  double shoulder_height = 1.45, shoulder_half_width = 0.19;
  double neck_bottom = 1.50, neck_top = 1.58, neck_radius = 0.05;
  double head_height = 1.66;
  cv::Vec3d head_semi{0.08, 0.11, 0.095};
  cv::Vec3d hair_offset{0, -0.035, 0.02};  // up and back, camera frame
  cv::Vec3d hair_semi{0.086, 0.10, 0.092};
  double upper_arm_radius = 0.045, forearm_radius = 0.034, wrist_radius = 0.027;
  double upper_arm_length = 0.30, forearm_length = 0.26, sleeve_fraction = 0.6;
  cv::Vec3d closed_hand_semi{0.04, 0.08, 0.03};
};

/// Two-link arm: the elbow `upper` from the shoulder and `fore` from the wrist, on the side `hint`
/// points to. A wrist out of reach gets a straight arm towards it.
cv::Vec3d SolveElbow(const cv::Vec3d& shoulder, const cv::Vec3d& wrist, double upper, double fore,
                     const cv::Vec3d& hint) {
  const cv::Vec3d sw = wrist - shoulder;
  const double d = cv::norm(sw);
  if (d < 1e-9) return shoulder + cv::Vec3d(0, upper, 0);
  const cv::Vec3d u = sw / d;
  if (d >= upper + fore || d <= std::abs(upper - fore)) return shoulder + upper * u;
  const double a = (upper * upper - fore * fore + d * d) / (2 * d);
  const double h = std::sqrt(std::max(0.0, upper * upper - a * a));
  cv::Vec3d v = hint - hint.dot(u) * u;
  if (cv::norm(v) < 1e-9) v = cv::Vec3d(0, 1, 0) - u[1] * u;
  v /= std::max(cv::norm(v), 1e-12);
  return shoulder + a * u + h * v;
}

}  // namespace

std::vector<std::string> PersonSpec::Validate() const {
  std::vector<std::string> problems;
  if (id < 1 || id > 255)
    problems.push_back("person id must be 1..255 (got " + std::to_string(id) + ")");
  if (!(size_scale >= 0.7 && size_scale <= 1.3))
    problems.push_back("person size_scale must be in [0.7, 1.3]");
  if (!(feet_m[2] > 0)) problems.push_back("person feet_m must be in front of the camera (z > 0)");
  return problems;
}

namespace {

/// One arm as built: the joints and, for a hanging arm, the closed hand's centre.
struct ArmPose {
  cv::Vec3d shoulder, elbow, wrist, hand;
  bool raised = false;
};

/// The skeleton of a person: every point AddPerson builds primitives from, so that the ground-truth
/// joints (PersonJointPositions) are the body as drawn.
struct PersonPose {
  Body body;
  double s = 1;
  cv::Vec3d feet{0, 0, 0};
  cv::Vec3d pelvis, torso, neck_bottom, neck_top, head;
  std::array<ArmPose, 2> arms;  // index 0 = the person's left (camera +x)

  /// A point `height` above the floor, `x` to the side and `dz` back, in body units.
  cv::Vec3d At(double x, double height, double dz = 0) const {
    // Camera y points down: a height h above the floor is y = floor - h.
    return {feet[0] + s * x, feet[1] - s * height, feet[2] + s * dz};
  }
};

PersonPose SolvePose(const PersonSpec& spec) {
  PersonPose pose;
  const Body& b = pose.body;
  pose.s = spec.size_scale;
  pose.feet = spec.feet_m;
  const double s = pose.s;
  pose.pelvis = pose.At(0, b.pelvis_height);
  pose.torso = pose.At(0, b.torso_height);
  pose.neck_bottom = pose.At(0, b.neck_bottom);
  pose.neck_top = pose.At(0, b.neck_top);
  pose.head = pose.At(0, b.head_height);
  for (int arm = 0; arm < 2; ++arm) {
    // Index 0 is the person's left, which faces the camera's +x.
    const double side = arm == 0 ? 1.0 : -1.0;
    ArmPose& a = pose.arms[arm];
    a.shoulder = pose.At(side * b.shoulder_half_width, b.shoulder_height);
    const std::optional<HandGeometry>& hand = spec.raised_hands[arm];
    a.raised = hand.has_value();
    if (hand) {
      a.wrist = hand->wrist_m;
      a.elbow = SolveElbow(a.shoulder, a.wrist, s * b.upper_arm_length, s * b.forearm_length,
                           hand->forearm_direction + cv::Vec3d(0.3 * side, 0.5, 0.3));
      a.hand = hand->palm_center_m;
    } else {
      a.elbow = a.shoulder + s * cv::Vec3d(side * 0.04, b.upper_arm_length, 0.0);
      a.wrist = a.elbow + s * cv::Vec3d(side * 0.01, b.forearm_length, -0.03);
      a.hand = a.wrist + s * cv::Vec3d(0, 0.07, 0);
    }
  }
  return pose;
}

}  // namespace

std::array<cv::Vec3d, kBodyJointCount> PersonJointPositions(const PersonSpec& spec) {
  ThrowIfInvalid(spec.Validate(), "PersonJointPositions");
  const PersonPose pose = SolvePose(spec);
  std::array<cv::Vec3d, kBodyJointCount> j{};
  const auto set = [&j](BodyJoint joint, const cv::Vec3d& p) { j[static_cast<int>(joint)] = p; };
  set(BodyJoint::kHead, pose.head);
  set(BodyJoint::kNeck, pose.neck_bottom);
  set(BodyJoint::kTorso, pose.torso);
  const ArmPose& left = pose.arms[0];
  const ArmPose& right = pose.arms[1];
  set(BodyJoint::kLeftShoulder, left.shoulder);
  set(BodyJoint::kRightShoulder, right.shoulder);
  set(BodyJoint::kLeftElbow, left.elbow);
  set(BodyJoint::kRightElbow, right.elbow);
  set(BodyJoint::kLeftWrist, left.wrist);
  set(BodyJoint::kRightWrist, right.wrist);
  set(BodyJoint::kLeftHand, left.hand);
  set(BodyJoint::kRightHand, right.hand);
  return j;
}

void AddPerson(Scene& scene, const PersonSpec& spec) {
  ThrowIfInvalid(spec.Validate(), "AddPerson");
  const PersonPose pose = SolvePose(spec);
  const Body& b = pose.body;
  const double s = pose.s;
  const auto at = [&pose](double x, double height) { return pose.At(x, height); };
  const auto add = [&](const Primitive& p, const cv::Vec3f& albedo) {
    scene.primitives.push_back(p.WithAlbedo(albedo).WithLabels(0, spec.id));
  };
  const cv::Matx33d eye = cv::Matx33d::eye();
  for (double side : {-1.0, 1.0}) {
    add(Primitive::Capsule(at(side * b.hip_half_width, b.hip_height),
                           at(side * (b.hip_half_width + 0.01), b.ankle_height), s * b.leg_radius),
        spec.trousers_bgr);
  }
  add(Primitive::Ellipsoid(pose.pelvis, eye, s * b.pelvis_semi), spec.trousers_bgr);
  add(Primitive::Ellipsoid(pose.torso, eye, s * b.torso_semi), spec.shirt_bgr);
  add(Primitive::Capsule(pose.neck_bottom, pose.neck_top, s * b.neck_radius), spec.skin_bgr);
  add(Primitive::Ellipsoid(pose.head, eye, s * b.head_semi), spec.skin_bgr);
  add(Primitive::Ellipsoid(pose.head + s * b.hair_offset, eye, s * b.hair_semi), spec.hair_bgr);

  for (const ArmPose& a : pose.arms) {
    const cv::Vec3d &shoulder = a.shoulder, &elbow = a.elbow, &wrist = a.wrist;
    if (!a.raised) add(Primitive::Ellipsoid(a.hand, eye, s * b.closed_hand_semi), spec.skin_bgr);
    add(Primitive::Capsule(shoulder, elbow, s * b.upper_arm_radius), spec.shirt_bgr);
    const cv::Vec3d sleeve_end = elbow + b.sleeve_fraction * (wrist - elbow);
    add(Primitive::Capsule(elbow, sleeve_end, s * b.forearm_radius), spec.shirt_bgr);
    // A raised arm's capsule ends one radius short of the wrist, so that its cap stops at the wrist
    // and the hand (cut at the wrist) is all hand.
    const cv::Vec3d along = (elbow - wrist) / std::max(cv::norm(elbow - wrist), 1e-9);
    const cv::Vec3d wrist_end = a.raised ? cv::Vec3d(wrist + s * b.wrist_radius * along) : wrist;
    add(Primitive::Capsule(sleeve_end, wrist_end, s * b.wrist_radius), spec.skin_bgr);
  }
}

}  // namespace rgbdhand
