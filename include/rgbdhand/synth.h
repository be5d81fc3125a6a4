#pragma once

/// \file synth.h
/// Synthetic RGB-D frames and sequences with exact ground truth (issue 3; docs/synth.md).
///
///   SynthParams params;                       // gestures, hands, people, noise, motion, ...
///   params.frames = 60;
///   SynthSequence seq(params, PresetCalibration(CameraPreset::kKinectV2), /*seed=*/7);
///   SynthFrame f = seq.Render(0);             // f.frame (RgbdFrame), f.ground_truth, f.hand_mask,
///   ...
///
/// Lower level: build a Scene yourself (synth_render.h, hand_model.h) and call RenderFrame().

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/frame.h"
#include "rgbdhand/ground_truth.h"
#include "rgbdhand/hand_model.h"
#include "rgbdhand/object_category.h"
#include "rgbdhand/synth_objects.h"
#include "rgbdhand/synth_render.h"

namespace rgbdhand {

/// Everything rendered for one frame.
struct SynthFrame {
  RgbdFrame frame;                ///< Colour, depth (with noise), timestamps, calibration.
  FrameGroundTruth ground_truth;  ///< Mask paths are left empty; the writer fills them in.
  cv::Mat hand_mask;          ///< CV_8UC1 at depth size: hand id, 0 = no hand (cut at the wrist).
  cv::Mat hand_mask_color;    ///< CV_8UC1 at colour size.
  cv::Mat person_mask;        ///< CV_8UC1 at depth size: person id (hands and forearms included).
  cv::Mat person_mask_color;  ///< CV_8UC1 at colour size.
  cv::Mat object_mask;        ///< CV_8UC1 at depth size: object id, 0 = no object.
  cv::Mat object_mask_color;  ///< CV_8UC1 at colour size.
  RenderedView depth_view;    ///< Noise-free geometry behind the depth image.
};

/// Ground truth of the hands and objects of `scene` (depth camera frame) given its noise-free depth
/// view.
FrameGroundTruth ComputeGroundTruth(const Scene& scene, const RenderedView& depth_view,
                                    const CameraIntrinsics& depth);

/// Renders a scene: depth (with `noise`, driven by `noise_seed`) in the depth camera, colour in the
/// colour camera, masks (hand, person, object) in both. `color_scene` is the scene at the colour
/// camera's capture time (in the depth camera frame too); pass `scene` again for a still scene.
/// \throws InvalidArgument on an invalid calibration, scene or noise model.
SynthFrame RenderFrame(const Scene& scene, const Scene& color_scene,
                       const RgbdCalibration& calibration, const DepthNoiseParams& noise,
                       uint64_t noise_seed);

/// A person standing on the floor facing the camera, built from ellipsoids and capsules.
struct PersonSpec {
  int id = 1;  ///< 1..255, its value in the person masks.
  cv::Vec3d feet_m{0, 1.1,
                   2.5};    ///< Point on the floor between the feet, depth camera frame (y down).
  double size_scale = 1.0;  ///< 1 = a 1.75 m adult; 0.7..1.3.
  cv::Vec3f skin_bgr = SkinAlbedo(0.3);
  cv::Vec3f shirt_bgr{0.6f, 0.3f, 0.2f};
  cv::Vec3f trousers_bgr{0.3f, 0.25f, 0.2f};
  cv::Vec3f hair_bgr{0.08f, 0.1f, 0.15f};
  /// A raised hand per side (index 0 = the person's left, 1 = right): a two-link arm (upper arm
  /// 0.30 m, forearm 0.26 m, times size_scale) reaches from the shoulder to the hand's wrist, the
  /// elbow bent down and outwards (towards the hand's forearm direction). No hand: the arm hangs
  /// down and ends in a closed hand that is part of the person but not labelled as a hand.
  std::array<std::optional<HandGeometry>, 2> raised_hands;

  std::vector<std::string> Validate() const;
};

/// Appends the person's primitives (labelled person_id = spec.id, hand_id = 0) to the scene.
void AddPerson(Scene& scene, const PersonSpec& spec);

/// The body joints of the person AddPerson builds (same measurements, same elbow solution), depth
/// camera frame, indexed by BodyJoint (docs/synth.md, "Joints"): head and torso = centres of their
/// ellipsoids; neck = base of the neck; shoulders = where the upper-arm capsules start; elbows and
/// wrists = the arm's joints; hand = the raised hand's palm_center_m, or the centre of the closed
/// hand of a hanging arm.
/// \throws InvalidArgument when spec is invalid.
std::array<cv::Vec3d, kBodyJointCount> PersonJointPositions(const PersonSpec& spec);

/// Ground truth of a person placed as `spec` in a frame whose depth-camera person mask is
/// `person_mask` (CV_8UC1 at the depth size): the joints (PersonJointPositions) with their
/// projections, visible when inside the image and the mask at the rounded pixel is spec.id;
/// feet_m; mask_area_px = pixels of spec.id in the mask.
/// \throws InvalidArgument when spec is invalid or the mask is not CV_8UC1 at the depth size.
PersonGroundTruth ComputePersonGroundTruth(const PersonSpec& spec, double skin_tone,
                                           const cv::Mat& person_mask,
                                           const CameraIntrinsics& depth);

enum class MotionMode { kStatic, kPath };
std::string ToString(MotionMode mode);
std::optional<MotionMode> MotionModeFromString(std::string_view name);

enum class PoseMode {
  kPerson,  ///< A person in front of a robot: 1..3 m away, hand raised before the chest, palm
            ///< mostly to the camera.
  kFree,    ///< Hand anywhere in [min_hand_depth_m, max_hand_depth_m], any in-plane rotation.
};

/// Objects in sequences (docs/synth.md, "Objects").
enum class ObjectMode {
  kNone,   ///< No objects (clutter only).
  kHeld,   ///< The first raised hand (the right) of every person holds an object in a fist; a new
           ///< object (category, size, colour, yaw) at every gesture segment.
  kTable,  ///< 2 to 4 objects stand on the table top for the whole sequence, held by nobody.
};
std::string ToString(ObjectMode mode);  ///< none, held, table
std::optional<ObjectMode> ObjectModeFromString(std::string_view name);

struct SynthParams {
  int frames = 30;                          ///< Length of the sequence; 1..1000000.
  std::vector<Gesture> gestures;            ///< Gestures to draw from; empty = all eleven.
  int hands_per_person = 1;                 ///< Raised hands per person: 1 (right) or 2.
  /// 1..6. One or two people stand as before issue 11. Three or more (docs/synth.md, "People
  /// layout") each get their own horizontal slice of the depth camera's view, left to right, at a
  /// depth drawn in [person_min_depth_m, person_max_depth_m] (raised so that their heads and
  /// raised hands fit in the image); when the slices do not fit, people are pushed back towards
  /// 4.5 m (beyond person_max_depth_m when needed). Nobody can then touch or hide anyone else's head, torso, shoulders or raised hands
  /// (kPerson only; held objects may reach into a neighbour's slice when they do not fit).
  int people = 1;
  DepthNoiseParams noise = Kinect2Noise();  ///< noise.enabled = false gives exact depth.
  double skin_tone = -1;  ///< 0 (very light) .. 1 (very dark); < 0 = random per person.
  MotionMode motion = MotionMode::kPath;  ///< kStatic: nobody moves (fingers still change gesture).
  PoseMode pose_mode = PoseMode::kPerson;
  double person_min_depth_m = 1.0;  ///< kPerson: distance of the person; >= 0.6.
  double person_max_depth_m = 3.0;  ///<   <= 4.0 and >= person_min_depth_m.
  double min_hand_depth_m = 0.5;    ///< kFree: depth of the wrist; >= 0.3.
  double max_hand_depth_m = 3.5;    ///<   <= 4.0 and >= min_hand_depth_m.
  double out_of_plane_cone_deg =
      35;                          ///< Largest tilt of the palm normal from the camera axis; 0..80.
  double in_plane_range_deg = 30;  ///< kPerson: in-plane rotation within +-this; kFree: any.
  double hand_scale_min = 0.85;    ///< Hand size per person, uniform in [min, max]; 0.5..2.
  double hand_scale_max = 1.1;
  double joint_noise_deg = 4;  ///< Per-joint perturbation (standard deviation); 0..20.
  double frame_rate_hz = 30;   ///< Depth frame rate; 1..120.
  int64_t timestamp_jitter_us =
      1500;  ///< Uniform +-jitter on each depth and each colour timestamp; >= 0.
  int64_t color_offset_max_us = 5000;  ///< Colour clock offset, uniform +-this per sequence; >= 0.
  double gesture_min_s = 1.0;  ///< Each gesture is held for a uniform duration in [min, max] s.
  double gesture_max_s = 2.5;
  double transition_s =
      0.25;  ///< Fingers blend from one gesture to the next over this; < gesture_min_s.
  int clutter_objects = 6;                 ///< Boxes and cylinders on the table and floor; 0..30.
  ObjectMode objects = ObjectMode::kNone;  ///< Held or standing objects (synth_objects.h).
  std::vector<ObjectCategory> object_categories;  ///< Categories to draw from; empty = all six.
  HandDimensions hand_dimensions;

  std::vector<std::string> Validate() const;
};

/// A deterministic synthetic sequence: the room, the people, their paths and gesture schedules are
/// drawn from `seed` at construction; frame `i` is rendered on demand with noise seeded by (seed,
/// i), so Render(i) gives the same result in any order and on any machine.
class SynthSequence {
 public:
  /// \throws InvalidArgument on invalid params or calibration.
  SynthSequence(const SynthParams& params, const RgbdCalibration& calibration, uint64_t seed);

  int size() const;
  const RgbdCalibration& calibration() const;
  int64_t DepthTimestampUs(int index) const;
  int64_t ColorTimestampUs(int index) const;
  /// The scene at a time (seconds from the start), depth camera frame.
  Scene SceneAt(double time_s) const;
  /// \throws InvalidArgument when index is out of range.
  SynthFrame Render(int index) const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

/// Colour intrinsics scaled to another image size (focal lengths and principal point scale with the
/// size, pixel centres kept at integers), distortion dropped.
CameraIntrinsics ScaleIntrinsics(const CameraIntrinsics& k, cv::Size size);

}  // namespace rgbdhand
