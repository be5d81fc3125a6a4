// Synthetic people (issue 11): body joints from the body model, their ground truth (pixels,
// visibility, JSON), and the layout of three to six people.

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <gtest/gtest.h>

#include "rgbdhand/error.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/synth.h"

namespace rgbdhand {
namespace {

const cv::Vec3d& Joint(const std::array<cv::Vec3d, kBodyJointCount>& j, BodyJoint b) {
  return j[static_cast<int>(b)];
}
const JointGroundTruth& Joint(const PersonGroundTruth& p, BodyJoint b) {
  return p.joints[static_cast<int>(b)];
}

/// A person at `feet` whose right hand (index 1) is raised before the chest.
PersonSpec RaisedRightHandPerson(const cv::Vec3d& feet, double size_scale = 1.0, int id = 1) {
  PersonSpec spec;
  spec.id = id;
  spec.feet_m = feet;
  spec.size_scale = size_scale;
  HandPlacement placement;
  placement.side = HandSide::kRight;
  placement.wrist_m = feet + cv::Vec3d(-0.2 * size_scale, -1.3 * size_scale, -0.3);
  placement.rotation = PalmTowardCameraRotation();
  spec.raised_hands[1] = PoseHand(GestureJoints(Gesture::kOpen), placement);
  return spec;
}

/// Scene of people standing on a floor 1.1 m below the camera, in front of a far wall.
Scene PeopleScene(const std::vector<PersonSpec>& people) {
  Scene s;
  s.primitives.push_back(Primitive::Plane({0, 1.1, 0}, {0, -1, 0}));
  s.primitives.push_back(Primitive::Plane({0, 0, 6.0}, {0, 0, -1}));
  for (const PersonSpec& p : people) {
    int hand_id = p.id * 2;
    for (const auto& hand : p.raised_hands) {
      if (!hand) continue;
      SceneHand h;
      h.id = hand_id++;
      h.person_id = p.id;
      h.geometry = *hand;
      s.AddHand(h, p.skin_bgr);
    }
    AddPerson(s, p);
  }
  return s;
}

bool Near(const cv::Vec3d& a, const cv::Vec3d& b, double tol = 1e-9) {
  return cv::norm(a - b) < tol;
}

TEST(SynthPeople, JointsAreTheBodyModelsAsBuilt) {
  const double s = 1.1;
  const PersonSpec spec = RaisedRightHandPerson({0.3, 1.1, 2.5}, s);
  const auto j = PersonJointPositions(spec);
  Scene scene;
  AddPerson(scene, spec);
  // Shoulders: where the upper-arm capsules (radius 0.045 * s) start; the elbow is at their end.
  for (BodyJoint shoulder : {BodyJoint::kLeftShoulder, BodyJoint::kRightShoulder}) {
    const BodyJoint elbow =
        shoulder == BodyJoint::kLeftShoulder ? BodyJoint::kLeftElbow : BodyJoint::kRightElbow;
    int found = 0;
    for (const Primitive& p : scene.primitives) {
      if (p.shape == PrimitiveShape::kCapsule && Near(p.center_m, Joint(j, shoulder))) {
        EXPECT_NEAR(p.radius_m, 0.045 * s, 1e-12);
        EXPECT_TRUE(Near(p.end_m, Joint(j, elbow)));
        ++found;
      }
    }
    EXPECT_EQ(found, 1) << ToString(shoulder);
  }
  // The raised (right) arm is solved to the upper arm's length; the hanging one is drawn
  // 0.04 * s out and 0.30 * s down.
  EXPECT_NEAR(cv::norm(Joint(j, BodyJoint::kRightElbow) - Joint(j, BodyJoint::kRightShoulder)),
              0.30 * s, 1e-9);
  EXPECT_NEAR(cv::norm(Joint(j, BodyJoint::kLeftElbow) - Joint(j, BodyJoint::kLeftShoulder)),
              s * std::hypot(0.04, 0.30), 1e-9);
  // The person's left is camera +x.
  EXPECT_GT(Joint(j, BodyJoint::kLeftShoulder)[0], Joint(j, BodyJoint::kRightShoulder)[0]);
  EXPECT_NEAR(Joint(j, BodyJoint::kLeftShoulder)[0] - spec.feet_m[0], 0.19 * s, 1e-12);
  // The raised arm reaches the hand's wrist; the forearm has its length.
  const HandGeometry& hand = *spec.raised_hands[1];
  EXPECT_TRUE(Near(Joint(j, BodyJoint::kRightWrist), hand.wrist_m));
  EXPECT_NEAR(cv::norm(Joint(j, BodyJoint::kRightWrist) - Joint(j, BodyJoint::kRightElbow)),
              0.26 * s, 1e-9);
  EXPECT_TRUE(Near(Joint(j, BodyJoint::kRightHand), hand.palm_center_m));
  // The hanging left arm: its hand is the closed-hand ellipsoid's centre, 0.07 * s below the wrist.
  EXPECT_TRUE(Near(Joint(j, BodyJoint::kLeftHand),
                   Joint(j, BodyJoint::kLeftWrist) + s * cv::Vec3d(0, 0.07, 0)));
  // Head and torso are ellipsoid centres; the neck is the neck capsule's lower end.
  const auto has = [&](PrimitiveShape shape, const cv::Vec3d& c) {
    return std::any_of(scene.primitives.begin(), scene.primitives.end(),
                       [&](const Primitive& p) { return p.shape == shape && Near(p.center_m, c); });
  };
  EXPECT_TRUE(has(PrimitiveShape::kEllipsoid, Joint(j, BodyJoint::kHead)));
  EXPECT_TRUE(has(PrimitiveShape::kEllipsoid, Joint(j, BodyJoint::kTorso)));
  EXPECT_TRUE(has(PrimitiveShape::kEllipsoid, Joint(j, BodyJoint::kLeftHand)));
  EXPECT_TRUE(has(PrimitiveShape::kCapsule, Joint(j, BodyJoint::kNeck)));
  EXPECT_NEAR(spec.feet_m[1] - Joint(j, BodyJoint::kHead)[1], 1.66 * s, 1e-12);
  EXPECT_NEAR(spec.feet_m[1] - Joint(j, BodyJoint::kNeck)[1], 1.50 * s, 1e-12);
  EXPECT_NEAR(spec.feet_m[1] - Joint(j, BodyJoint::kTorso)[1], 1.25 * s, 1e-12);

  PersonSpec bad = spec;
  bad.size_scale = 3;
  EXPECT_THROW(PersonJointPositions(bad), InvalidArgument);
}

TEST(SynthPeople, GroundTruthPixelsAreProjectionsAndVisibilityFollowsTheMask) {
  SynthParams params;
  params.frames = 4;
  params.people = 2;
  params.hands_per_person = 2;
  params.noise = NoDepthNoise();
  const SynthSequence seq(params, PresetCalibration(CameraPreset::kKinectV2), 5);
  const CameraIntrinsics& k = seq.calibration().depth;
  const SynthFrame f = seq.Render(3);
  ASSERT_EQ(f.ground_truth.people.size(), 2u);
  for (const PersonGroundTruth& p : f.ground_truth.people) {
    EXPECT_EQ(p.mask_area_px, cv::countNonZero(f.person_mask == p.id));
    EXPECT_GT(p.mask_area_px, 500);
    for (BodyJoint b : AllBodyJoints()) {
      const JointGroundTruth& t = Joint(p, b);
      const cv::Point2d px = Project(k, cv::Point3d(t.position_m));
      EXPECT_NEAR(t.pixel.col, px.x, 1e-9);
      EXPECT_NEAR(t.pixel.row, px.y, 1e-9);
      const int row = static_cast<int>(std::lround(t.pixel.row));
      const int col = static_cast<int>(std::lround(t.pixel.col));
      const bool inside = row >= 0 && row < k.height && col >= 0 && col < k.width;
      EXPECT_EQ(t.visible, inside && f.person_mask.at<uchar>(row, col) == p.id) << ToString(b);
    }
    EXPECT_TRUE(Joint(p, BodyJoint::kHead).visible);
    EXPECT_TRUE(Joint(p, BodyJoint::kTorso).visible);
    // The floor under the feet: feet_m is on the room's floor, below the torso.
    EXPECT_GT(p.feet_m[1], Joint(p, BodyJoint::kTorso).position_m[1]);
  }
  // Both raised hands: the hand joints are the hands' palm centres (same frame, same time).
  for (const HandGroundTruth& h : f.ground_truth.hands) {
    const PersonGroundTruth& p = f.ground_truth.people[h.person_id - 1];
    const BodyJoint b = h.side == HandSide::kLeft ? BodyJoint::kLeftHand : BodyJoint::kRightHand;
    EXPECT_LT(cv::norm(Joint(p, b).position_m - h.palm_center_m), 1e-9);
  }
}

TEST(SynthPeople, JointsHiddenByAnotherPersonOrOutsideTheImageAreNotVisible) {
  const RgbdCalibration cal = PresetCalibration(CameraPreset::kKinectV2);
  const PersonSpec back = RaisedRightHandPerson({0.0, 1.1, 3.0}, 1.0, 1);
  const PersonSpec front = RaisedRightHandPerson({0.0, 1.1, 1.8}, 1.0, 2);
  const PersonSpec outside = RaisedRightHandPerson({4.0, 1.1, 2.0}, 1.0, 3);  // beyond the right edge
  const Scene scene = PeopleScene({back, front, outside});
  const SynthFrame f = RenderFrame(scene, scene, cal, NoDepthNoise(), 1);
  const PersonGroundTruth b = ComputePersonGroundTruth(back, 0.3, f.person_mask, cal.depth);
  const PersonGroundTruth a = ComputePersonGroundTruth(front, 0.3, f.person_mask, cal.depth);
  const PersonGroundTruth o = ComputePersonGroundTruth(outside, 0.3, f.person_mask, cal.depth);
  // The person in front hides the torso and neck of the one behind, directly behind them.
  EXPECT_FALSE(Joint(b, BodyJoint::kTorso).visible);
  EXPECT_FALSE(Joint(b, BodyJoint::kNeck).visible);
  EXPECT_TRUE(Joint(a, BodyJoint::kTorso).visible);
  EXPECT_TRUE(Joint(a, BodyJoint::kHead).visible);
  for (BodyJoint j : AllBodyJoints()) {
    EXPECT_FALSE(Joint(o, j).visible) << ToString(j);
    EXPECT_GT(Joint(o, j).pixel.col, cal.depth.width);
  }
  EXPECT_EQ(o.mask_area_px, 0);
  EXPECT_GT(b.mask_area_px, 0);
  EXPECT_THROW(ComputePersonGroundTruth(back, 0.3, cv::Mat(), cal.depth), InvalidArgument);
}

TEST(SynthPeople, JointsRoundTripThroughJsonAndAreOptionalOnRead) {
  SynthParams params;
  params.frames = 2;
  params.noise = NoDepthNoise();
  const SynthSequence seq(params, PresetCalibration(CameraPreset::kKinectV2), 11);
  const FrameGroundTruth gt = seq.Render(1).ground_truth;
  const std::string line = GroundTruthToJson(gt);
  const FrameGroundTruth back = GroundTruthFromJson(line);
  ASSERT_EQ(back.people.size(), 1u);
  const PersonGroundTruth& a = gt.people[0];
  const PersonGroundTruth& b = back.people[0];
  EXPECT_EQ(b.mask_area_px, a.mask_area_px);
  EXPECT_LT(cv::norm(b.feet_m - a.feet_m), 1e-6);
  for (BodyJoint j : AllBodyJoints()) {
    EXPECT_LT(cv::norm(Joint(b, j).position_m - Joint(a, j).position_m), 1e-6) << ToString(j);
    EXPECT_NEAR(Joint(b, j).pixel.row, Joint(a, j).pixel.row, 1e-3);
    EXPECT_NEAR(Joint(b, j).pixel.col, Joint(a, j).pixel.col, 1e-3);
    EXPECT_EQ(Joint(b, j).visible, Joint(a, j).visible);
  }
  EXPECT_EQ(GroundTruthToJson(back), line);  // rounding is stable
  EXPECT_NE(line.find("\"left_shoulder\":{\"m\":["), std::string::npos) << line;

  // Files written before issue 11 have people without body fields.
  const std::string old_line = R"({"frame":0,"timestamp_us":1,"color_timestamp_us":2,)"
                               R"("hand_mask":"","hand_mask_color":"","person_mask":"",)"
                               R"("person_mask_color":"","people":[{"id":1,"skin_tone":0.5}],)"
                               R"("hands":[]})";
  const FrameGroundTruth old = GroundTruthFromJson(old_line);
  ASSERT_EQ(old.people.size(), 1u);
  EXPECT_EQ(old.people[0].mask_area_px, 0);
  EXPECT_FALSE(Joint(old.people[0], BodyJoint::kHead).visible);

  // Present but malformed: InvalidArgument naming the field.
  const auto expect_error = [&](const std::string& from, const std::string& to,
                                const std::string& field) {
    std::string bad = line;
    const size_t at = bad.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    bad.replace(at, from.size(), to);
    try {
      GroundTruthFromJson(bad);
      ADD_FAILURE() << "accepted " << to;
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  expect_error("\"feet_m\":[", "\"feet_m\":[\"x\",", "people[0].feet_m");
  expect_error("\"mask_area_px\":" + std::to_string(a.mask_area_px) + ",\"skin_tone\"",
               "\"mask_area_px\":1.5,\"skin_tone\"", "people[0].mask_area_px");
  expect_error("\"joints\":{", "\"joints\":{\"tail\":{},", "people[0].joints");
  expect_error("\"joints\":{", "\"joints\":[],\"x\":{", "people[0].joints");
  expect_error("\"head\":{\"m\":[", "\"head\":{\"m\":[1,", "people[0].joints.head.m");
  expect_error("\"neck\":{\"m\":", "\"neck\":{\"q\":", "people[0].joints.neck");
  expect_error("\"torso\":{\"m\":", "\"torso\":{\"px\":{\"row\":1},\"n\":", "people[0].joints.torso");
}

/// u = x / z range spanned by a primitive (conservative: boxes around ellipsoids, spheres and
/// capsule ends).
std::pair<double, double> SpanU(const Primitive& p) {
  std::vector<std::pair<cv::Vec3d, double>> balls;
  if (p.shape == PrimitiveShape::kEllipsoid) {
    // Exact half extents along camera x and z.
    const auto half = [&](int axis) {
      double sum = 0;
      for (int a = 0; a < 3; ++a) sum += std::pow(p.rotation(axis, a) * p.size_m[a], 2);
      return std::sqrt(sum);
    };
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (double dx : {-half(0), half(0)}) {
      for (double dz : {-half(2), half(2)}) {
        lo = std::min(lo, (p.center_m[0] + dx) / (p.center_m[2] + dz));
        hi = std::max(hi, (p.center_m[0] + dx) / (p.center_m[2] + dz));
      }
    }
    return {lo, hi};
  }
  if (p.shape == PrimitiveShape::kCapsule) {
    balls = {{p.center_m, p.radius_m}, {p.end_m, p.radius_m}};
  } else if (const auto sphere = p.BoundingSphere()) {
    balls = {*sphere};
  }
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& [c, r] : balls) {
    for (double dx : {-r, r}) {
      for (double dz : {-r, r}) {
        const double u = (c[0] + dx) / (c[2] + dz);
        lo = std::min(lo, u);
        hi = std::max(hi, u);
      }
    }
  }
  return {lo, hi};
}

struct CrowdCase {
  int people;
  int hands;
  ObjectMode objects;
};

TEST(SynthPeople, ThreeToSixPeopleStayApartInViewAndClearOfTheRoom) {
  const RgbdCalibration cal = PresetCalibration(CameraPreset::kKinectV2);
  // Held objects are kept in their person's slice where they fit (three people); with more they
  // may reach into a neighbour's, so only the bodies and hands are checked there.
  const CrowdCase cases[] = {{3, 1, ObjectMode::kHeld}, {4, 2, ObjectMode::kNone},
                             {5, 1, ObjectMode::kTable}, {6, 2, ObjectMode::kNone},
                             {6, 1, ObjectMode::kHeld}};
  for (const CrowdCase& c : cases) {
    for (uint64_t seed : {1, 2, 3}) {
      SCOPED_TRACE("people " + std::to_string(c.people) + " seed " + std::to_string(seed));
      SynthParams params;
      params.frames = 90;
      params.people = c.people;
      params.hands_per_person = c.hands;
      params.objects = c.objects;
      params.noise = NoDepthNoise();
      const SynthSequence seq(params, cal, seed);
      // Geometry at many times: every person (with hands and held objects) in its own slice of u,
      // so nobody touches or hides anyone; the room's furniture and clutter clear of everyone.
      for (int step = 0; step <= 30; ++step) {
        const Scene scene = seq.SceneAt(step * (params.frames + 2) / params.frame_rate_hz / 30);
        std::map<int, int> person_of_hand;
        for (const SceneHand& h : scene.hands) person_of_hand[h.id] = h.person_id;
        std::vector<std::pair<double, double>> span(
            c.people + 1, {std::numeric_limits<double>::infinity(),
                           -std::numeric_limits<double>::infinity()});
        const auto extend = [&](int person, const Primitive& p) {
          const auto [lo, hi] = SpanU(p);
          span[person].first = std::min(span[person].first, lo);
          span[person].second = std::max(span[person].second, hi);
        };
        for (const Primitive& p : scene.primitives) {
          if (p.person_id > 0) extend(p.person_id, p);
        }
        for (const SceneObject& o : scene.objects) {
          if (o.hand_id == 0 || c.people > 3) continue;
          for (const Primitive& p : ObjectPrimitives(o.spec)) extend(person_of_hand[o.hand_id], p);
        }
        for (int i = 1; i < c.people; ++i) {
          EXPECT_LT(span[i].second, span[i + 1].first) << "people " << i << ", " << i + 1;
        }
        for (const Primitive& room : scene.primitives) {
          if (room.person_id > 0 || room.hand_id > 0 || room.object_id > 0 ||
              room.shape == PrimitiveShape::kPlane)
            continue;
          for (const Primitive& p : scene.primitives) {
            if (p.person_id == 0) continue;
            if (p.shape == PrimitiveShape::kCapsule) {
              for (int t = 0; t <= 4; ++t) {
                const cv::Vec3d q = p.center_m + (t / 4.0) * (p.end_m - p.center_m);
                EXPECT_GT(SignedDistance(room, q), p.radius_m) << ToString(room.shape);
              }
            } else if (const auto sphere = p.BoundingSphere()) {
              EXPECT_GT(SignedDistance(room, sphere->first), sphere->second)
                  << ToString(room.shape);
            }
          }
        }
      }
      // Rendered: head, torso, shoulders and the raised hands of everyone in view and unhidden.
      for (int index : {0, params.frames - 1}) {
        const SynthFrame f = seq.Render(index);
        ASSERT_EQ(static_cast<int>(f.ground_truth.people.size()), c.people);
        std::vector<double> depths;
        for (const PersonGroundTruth& p : f.ground_truth.people) {
          SCOPED_TRACE("person " + std::to_string(p.id) + " frame " + std::to_string(index));
          for (BodyJoint j : {BodyJoint::kHead, BodyJoint::kTorso, BodyJoint::kLeftShoulder,
                              BodyJoint::kRightShoulder}) {
            if (c.objects == ObjectMode::kHeld) {
              // The person's own held object may be in front of their chest; nobody else is.
              const int row = static_cast<int>(std::lround(Joint(p, j).pixel.row));
              const int col = static_cast<int>(std::lround(Joint(p, j).pixel.col));
              ASSERT_TRUE(row >= 0 && row < cal.depth.height && col >= 0 && col < cal.depth.width);
              const int seen = f.person_mask.at<uchar>(row, col);
              EXPECT_TRUE(seen == p.id || (seen == 0 && f.object_mask.at<uchar>(row, col) > 0))
                  << ToString(j) << " sees person " << seen;
            } else {
              EXPECT_TRUE(Joint(p, j).visible) << ToString(j);
            }
          }
          EXPECT_GT(p.mask_area_px, 400);
          EXPECT_GE(p.feet_m[2], params.person_min_depth_m);
          EXPECT_LE(p.feet_m[2], 4.5 + 1e-9);
          depths.push_back(p.feet_m[2]);
        }
        for (const HandGroundTruth& h : f.ground_truth.hands) {
          const PersonGroundTruth& p = f.ground_truth.people[h.person_id - 1];
          const BodyJoint b =
              h.side == HandSide::kLeft ? BodyJoint::kLeftHand : BodyJoint::kRightHand;
          EXPECT_TRUE(Joint(p, b).visible) << "hand " << h.id;
          EXPECT_GT(h.mask_area_px, 20) << "hand " << h.id;
        }
        // Varied depths (unless all had to be pushed back to 4 m), spread across the view.
        if (*std::min_element(depths.begin(), depths.end()) < 4.0 - 1e-6) {
          EXPECT_GT(*std::max_element(depths.begin(), depths.end()) -
                        *std::min_element(depths.begin(), depths.end()),
                    0.05);
        }
        const double first_col = Joint(f.ground_truth.people.front(), BodyJoint::kHead).pixel.col;
        const double last_col = Joint(f.ground_truth.people.back(), BodyJoint::kHead).pixel.col;
        EXPECT_GT(last_col - first_col, 0.4 * cal.depth.width);
      }
    }
  }
}

TEST(SynthPeople, ValidateAcceptsOneToSixPeople) {
  SynthParams p;
  for (int n = 1; n <= 6; ++n) {
    p.people = n;
    EXPECT_TRUE(p.Validate().empty()) << n;
  }
  for (int n : {0, 7}) {
    p.people = n;
    const std::vector<std::string> problems = p.Validate();
    ASSERT_EQ(problems.size(), 1u) << n;
    EXPECT_NE(problems[0].find("people must be 1..6"), std::string::npos) << problems[0];
    EXPECT_THROW(SynthSequence(p, PresetCalibration(CameraPreset::kKinectV2), 1), InvalidArgument);
  }
}

}  // namespace
}  // namespace rgbdhand
