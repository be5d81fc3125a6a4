#pragma once

/// \file ground_truth.h
/// Exact ground truth of a synthetic frame (one groundtruth.jsonl line; schema in docs/synth.md).
/// Positions are metres in the depth camera frame; pixels are continuous depth-image coordinates
/// (col = x, row = y, pixel centres at integers).

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/body_joint.h"
#include "rgbdhand/camera.h"
#include "rgbdhand/hand_model.h"
#include "rgbdhand/object_category.h"

namespace rgbdhand {

struct PixelRc {
  double row = 0;
  double col = 0;
};

struct FingertipGroundTruth {
  Finger finger = Finger::kThumb;
  /// The fingertip as the depth camera sees it: the point of the distal end cap nearest the camera.
  cv::Vec3d position_m{0, 0, 0};
  PixelRc pixel;             ///< Projection of position_m into the depth image.
  cv::Vec3d tip_m{0, 0, 0};  ///< Anatomical tip: the end of the finger along the distal phalanx.
  bool extended = false;     ///< The gesture holds this finger extended.
  /// Inside the depth image and not occluded: the noise-free depth render at `pixel` hits this hand
  /// within a few millimetres of position_m.
  bool visible = false;
};

struct PointingRay {
  cv::Vec3d origin_m{0, 0, 0};   ///< The index fingertip (anatomical tip).
  cv::Vec3d direction{0, 0, 1};  ///< Unit, along the index finger's distal phalanx.
};

struct HandGroundTruth {
  int id = 0;         ///< Value of this hand in the hand masks, 1..255.
  int person_id = 0;  ///< 0 = no person.
  HandSide side = HandSide::kRight;
  Gesture gesture = Gesture::kOpen;
  bool in_transition = false;  ///< Fingers moving between two gestures.
  std::vector<Finger> extended_fingers;
  cv::Vec3d palm_center_m{0, 0, 0};
  PixelRc palm_center_px;
  std::array<FingertipGroundTruth, kFingerCount> fingertips{};  ///< Indexed by Finger.
  std::optional<PointingRay> pointing_ray;                      ///< Only for Gesture::kPoint.
  int mask_area_px = 0;  ///< Pixels of this hand in the depth-camera hand mask.
};

/// A joint of the synthetic person's body model (docs/synth.md, "Joints"): the centre of the
/// joint inside the body, not a point on its surface.
struct JointGroundTruth {
  cv::Vec3d position_m{0, 0, 0};  ///< Depth camera frame, metres.
  PixelRc pixel;                  ///< Projection of position_m into the depth image.
  /// Inside the depth image and not hidden: the person mask at `pixel` is this person (the joint's
  /// own body part is what the camera sees there, not another person or an object in front).
  bool visible = false;
};

struct PersonGroundTruth {
  int id = 0;
  double skin_tone = 0;  ///< 0 very light .. 1 very dark.
  std::array<JointGroundTruth, kBodyJointCount> joints{};  ///< Indexed by BodyJoint.
  cv::Vec3d feet_m{0, 0, 0};  ///< Point on the floor between the feet.
  int mask_area_px = 0;       ///< Pixels of this person in the depth-camera person mask.
};

/// An object held in a hand or standing on a table (synth_objects.h).
struct ObjectGroundTruth {
  int id = 0;  ///< Value of this object in the object masks, 1..255.
  ObjectCategory category = ObjectCategory::kCup;
  int hand_id = 0;              ///< The hand holding it; 0 = standing, not held.
  cv::Vec3d center_m{0, 0, 0};  ///< Centre of its bounding box (ObjectSpec::center_m).
  PixelRc center_px;            ///< Projection of center_m into the depth image.
  double distance_m = 0;        ///< |center_m|, metres from the depth camera.
  /// Full bounding-box extents in the object frame (ObjectSpec::size_m), metres.
  cv::Vec3d size_m{0, 0, 0};
  int mask_area_px = 0;  ///< Pixels of this object in the depth-camera object mask.
};

struct FrameGroundTruth {
  int frame = 0;
  int64_t timestamp_us = 0;
  int64_t color_timestamp_us = 0;
  std::string hand_mask;  ///< Relative paths of the mask images; empty when not written.
  std::string hand_mask_color;
  std::string person_mask;
  std::string person_mask_color;
  std::string object_mask;  ///< Empty when the sequence has no objects.
  std::string object_mask_color;
  std::vector<PersonGroundTruth> people;
  std::vector<HandGroundTruth> hands;
  std::vector<ObjectGroundTruth> objects;  ///< Every object of the scene, visible or not.
};

}  // namespace rgbdhand
