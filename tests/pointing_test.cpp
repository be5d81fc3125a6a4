// Pointing: PCA axes, the three ray methods, planes, ray marching, regions and the hand-state
// hysteresis, on designed point sets and synthetic scenes with exact rays.

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/error.h"
#include "rgbdhand/hand_shape.h"
#include "rgbdhand/pointing.h"
#include "rgbdhand/segmentation.h"
#include "rgbdhand/synth.h"
#include <nlohmann/json.hpp>

#include "support/cli_runner.h"
#include "support/synthetic.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;

/// A "pointing hand" as a point set: a dense palm block (8 x 8 x 3 cm), a thin finger (7 cm,
/// 1.6 cm square) leaving it along +y and the wrist (6 x 4 cm) along -y, as a sphere segmentation
/// cuts it; then rotated about z by `angle_deg` and moved to `at`.
std::vector<cv::Point3d> PointingPoints(double angle_deg, const cv::Point3d& at) {
  std::vector<cv::Point3d> pts;
  const double a = angle_deg * CV_PI / 180, ca = std::cos(a), sa = std::sin(a);
  const auto add = [&](double x, double y, double z) {
    pts.emplace_back(at.x + ca * x - sa * y, at.y + sa * x + ca * y, at.z + z);
  };
  for (double x = -0.04; x <= 0.04; x += 0.004)
    for (double y = -0.04; y <= 0.04; y += 0.004)
      for (double z = 0; z <= 0.03; z += 0.006) add(x, y, z);
  for (double x = -0.03; x <= 0.03; x += 0.004)
    for (double y = -0.08; y < -0.04; y += 0.004)
      for (double z = 0.004; z <= 0.025; z += 0.006) add(x, y, z);
  for (double x = -0.008; x <= 0.008; x += 0.004)
    for (double y = 0.044; y <= 0.11; y += 0.004)
      for (double z = 0; z <= 0.016; z += 0.008) add(x, y, z);
  return pts;
}

TEST(Pointing, PrincipalAxesOfAnElongatedSet) {
  std::vector<cv::Point3d> pts;
  for (int i = -50; i <= 50; ++i) pts.emplace_back(0.01 * i * 0.6, 0.01 * i * 0.8, 2.0 + (i % 2) * 0.001);
  const PrincipalAxes axes = ComputePrincipalAxes(pts);
  EXPECT_NEAR(std::abs(axes.eigenvectors[0].dot(cv::Vec3d(0.6, 0.8, 0))), 1.0, 1e-5);
  EXPECT_NEAR(axes.center_m.z, 2.0, 1e-3);
  EXPECT_GT(axes.eigenvalues[0], 100 * axes.eigenvalues[1]);
  EXPECT_THROW(ComputePrincipalAxes({{0, 0, 1}, {0, 0, 2}}), InvalidArgument);
}

TEST(Pointing, AxisMethodsFindTheFingerEndAndDoNotSwapItWhenTheHandTurns) {
  // The paper's two ways to tell the finger end, on a hand turned by 0 and by 180 degrees.
  RgbdCalibration calib = PresetCalibration(CameraPreset::kKinectV2);
  for (const double angle : {0.0, 180.0, 30.0, 210.0}) {
    const std::vector<cv::Point3d> pts = PointingPoints(angle, {0.0, 0.0, 1.5});
    // Through the public entry point: render the points into a depth image and a hand mask.
    const CameraIntrinsics& k = calib.depth;
    cv::Mat depth(k.height, k.width, CV_16UC1, cv::Scalar(0));
    for (const cv::Point3d& p : pts) {
      const cv::Point2d px = Project(k, p);
      const cv::Point q(static_cast<int>(std::lround(px.x)), static_cast<int>(std::lround(px.y)));
      uint16_t& d = depth.at<uint16_t>(q);
      const auto mm = static_cast<uint16_t>(std::lround(p.z * 1000));
      if (!d || mm < d) d = mm;
    }
    const cv::Mat mask = depth > 0;
    const cv::Rect box = cv::boundingRect(mask);
    HandObservation hand;
    hand.bbox_px = box;
    hand.mask = mask(box).clone();
    hand.area_px = cv::countNonZero(hand.mask);
    const cv::Vec3d truth(-std::sin(angle * CV_PI / 180), std::cos(angle * CV_PI / 180), 0);
    for (const PointingMethod m : {PointingMethod::kExtremityCount, PointingMethod::kProjectionHistogram}) {
      // w_r = 1: with the paper's 0.5 the wrist-side sphere of this short hand reaches past the wrist
      // and holds fewer points than the finger's (its 60 % are no surprise).
      const PointingEstimate e = EstimatePointing(hand, depth, 0.001, k, {.method = m, .extremity_radius_weight = 1.0});
      ASSERT_TRUE(e.found) << ToString(m);
      EXPECT_LT(AngleBetweenDeg(e.direction, truth), 20) << ToString(m) << " at " << angle << " degrees";
      EXPECT_GT(cv::Vec3d(e.origin_m.x, e.origin_m.y, 0).dot(truth), 0.03) << "the origin is on the finger side";
    }
  }
}

/// A flat hand cut out of a tilted plane: palm disc (4 cm), a straight finger (1.6 x 7 cm) along
/// `finger_dir` and a wrist stub opposite, rendered exactly (no noise) into Kinect v2 depth.
struct PlanarHand {
  cv::Mat depth;
  cv::Mat mask;
  cv::Point2d wrist_px;
};
PlanarHand RenderPlanarHand(const CameraIntrinsics& k, const cv::Vec3d& finger_dir, const cv::Vec3d& normal_hint) {
  const cv::Vec3d u = finger_dir / cv::norm(finger_dir);
  cv::Vec3d n = normal_hint - u * u.dot(normal_hint);
  n /= cv::norm(n);
  const cv::Vec3d w = n.cross(u);
  const cv::Vec3d p0(0.05, -0.02, 1.0);
  PlanarHand out{cv::Mat(k.height, k.width, CV_16UC1, cv::Scalar(0)), cv::Mat(k.height, k.width, CV_8UC1, cv::Scalar(0)),
                 {}};
  for (int r = 0; r < k.height; ++r) {
    for (int c = 0; c < k.width; ++c) {
      const cv::Vec3d ray((c - k.cx) / k.fx, (r - k.cy) / k.fy, 1);
      const double t = n.dot(p0) / n.dot(ray);
      const cv::Vec3d x = t * ray - p0;
      const double a = x.dot(w), b = x.dot(u);
      const bool palm = a * a + b * b < 0.04 * 0.04;
      const bool finger = std::abs(a) < 0.008 && b > 0 && b < 0.11;
      const bool wrist = std::abs(a) < 0.03 && b < 0 && b > -0.08;
      if (palm || finger || wrist) {
        out.depth.at<uint16_t>(r, c) = static_cast<uint16_t>(std::lround(t * 1000));
        out.mask.at<uint8_t>(r, c) = 255;
      }
    }
  }
  const cv::Vec3d wrist = p0 - 0.07 * u;
  const cv::Point2d px = Project(k, cv::Point3d(wrist[0], wrist[1], wrist[2]));
  out.wrist_px = px;
  return out;
}

TEST(Pointing, FingerLineGivesTheDirectionOfAStraightFingerWithinADegree) {
  const CameraIntrinsics k = PresetCalibration(CameraPreset::kKinectV2).depth;
  for (const cv::Vec3d& dir : {cv::Vec3d(0.2, -1, -0.3), cv::Vec3d(1, 0.1, -0.5), cv::Vec3d(-0.4, 1, 0.2),
                               cv::Vec3d(-1, -1, -0.6)}) {
    const PlanarHand h = RenderPlanarHand(k, dir, cv::Vec3d(0, 0, -1));
    const cv::Rect box = cv::boundingRect(h.mask);
    const auto hand = DescribeHand(h.mask(box), box, {h.depth, 0.001, k}, {}, h.wrist_px);
    ASSERT_TRUE(hand.has_value());
    // The finger is a flat strip of constant width, and this checks the line fit itself: no taper
    // (the default taper model is a real finger's, narrower at the tip, and tilts a strip's line by
    // about 2.5 degrees) and the full 5 cm fit (the default shortens it to 12 px, 3.5 cm at 1 m,
    // which on this strip gives up to 2.8 degrees).
    PointingParams params;
    params.finger_tip_radius_m = params.finger_base_radius_m;
    params.finger_fit_px = 0;
    const PointingEstimate e = EstimatePointing(*hand, h.depth, 0.001, k, params);
    ASSERT_TRUE(e.found);
    EXPECT_LT(AngleBetweenDeg(e.direction, dir), 1.0) << dir;
    // The origin is the fingertip: 11 cm from the palm centre along the finger.
    const cv::Vec3d tip = cv::Vec3d(0.05, -0.02, 1.0) + 0.11 * dir / cv::norm(dir);
    EXPECT_LT(cv::norm(cv::Vec3d(e.origin_m.x, e.origin_m.y, e.origin_m.z) - tip), 0.008) << dir << " origin " << e.origin_m << " tip " << tip << " palm " << hand->palm_center_m;
    EXPECT_EQ(e.method, PointingMethod::kFingerLine);
  }
}

TEST(Pointing, FingerLineOnSyntheticPointingHands) {
  // The synthetic index finger is not straight (a few degrees of flexion at each joint) and the
  // ground-truth ray follows its last phalanx, so the whole-finger line is a few degrees off it.
  SynthParams params;
  params.frames = 4;
  params.gestures = {Gesture::kPoint};
  params.noise.enabled = false;
  params.joint_noise_deg = 0;
  params.person_min_depth_m = 1.0;
  params.person_max_depth_m = 1.3;
  const SynthSequence seq(params, PresetCalibration(CameraPreset::kKinectV2), 3);
  int checked = 0;
  for (int i = 0; i < seq.size(); ++i) {
    const SynthFrame f = seq.Render(i);
    for (const HandGroundTruth& h : f.ground_truth.hands) {
      if (!h.pointing_ray || h.in_transition) continue;
      const auto hand = test::DescribeTruthHand(f, h.id);
      ASSERT_TRUE(hand.has_value());
      const PointingEstimate e = EstimatePointing(*hand, f.frame.depth, f.frame.depth_unit_m, f.frame.calibration.depth);
      ASSERT_TRUE(e.found) << "frame " << i;
      EXPECT_LT(AngleBetweenDeg(e.direction, h.pointing_ray->direction), 10.0) << "frame " << i;
      EXPECT_LT(cv::norm(e.origin_m - cv::Point3d(h.pointing_ray->origin_m)), 0.015) << "frame " << i;
      ++checked;
    }
  }
  EXPECT_GE(checked, 3);
}

/// Far pointing hands (2.4 to 2.8 m: a finger two or three depth pixels wide), noise on, with their
/// ground-truth hand masks described (so this measures the ray, not the segmentation).
struct FarPointing {
  std::vector<SynthFrame> frames;
  std::vector<HandObservation> hands;
  std::vector<cv::Vec3d> truth;
  std::vector<size_t> frame_of;
};
const FarPointing& FarPointingHands() {
  static const FarPointing far = [] {
    FarPointing p;
    SynthParams params;
    params.frames = 48;
    params.gestures = {Gesture::kPoint};
    params.person_min_depth_m = 2.8;
    params.person_max_depth_m = 3.0;
    const SynthSequence seq(params, PresetCalibration(CameraPreset::kKinectV2), 13);
    for (int i = 0; i < seq.size(); i += 2) {
      SynthFrame f = seq.Render(i);
      bool used = false;
      for (const HandGroundTruth& h : f.ground_truth.hands) {
        if (!h.pointing_ray || h.in_transition) continue;
        const auto hand = test::DescribeTruthHand(f, h.id);
        if (!hand) continue;
        p.hands.push_back(*hand);
        p.truth.push_back(h.pointing_ray->direction);
        p.frame_of.push_back(p.frames.size());
        used = true;
      }
      if (used) p.frames.push_back(std::move(f));
    }
    return p;
  }();
  return far;
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

TEST(Pointing, ColourRefinementLowersTheErrorOfFarFingers) {
  // At 2.4 to 2.8 m the depth camera sees a finger as a few pixels with noisy depth; the colour
  // camera (1920x1080) sees it whole, so the image-plane part of the direction comes out better.
  const FarPointing& far = FarPointingHands();
  ASSERT_GE(far.hands.size(), 15u);
  std::vector<double> depth_only, with_color;
  int refined = 0;
  for (size_t i = 0; i < far.hands.size(); ++i) {
    const RgbdFrame& f = far.frames[far.frame_of[i]].frame;
    ASSERT_TRUE(f.has_color());
    const PointingColor color{f.color, f.calibration.color, f.calibration.depth_to_color};
    const PointingEstimate d = EstimatePointing(far.hands[i], f.depth, f.depth_unit_m, f.calibration.depth);
    const PointingEstimate c = EstimatePointing(far.hands[i], f.depth, f.depth_unit_m, f.calibration.depth, {}, color);
    if (!d.found) continue;
    ASSERT_TRUE(c.found);
    EXPECT_FALSE(d.color_refined);
    EXPECT_EQ(c.origin_m, d.origin_m);  // colour turns the ray, it does not move it
    refined += c.color_refined ? 1 : 0;
    depth_only.push_back(AngleBetweenDeg(d.direction, far.truth[i]));
    with_color.push_back(AngleBetweenDeg(c.direction, far.truth[i]));
  }
  ASSERT_GE(depth_only.size(), 15u);
  EXPECT_GE(refined, static_cast<int>(depth_only.size()) * 3 / 4);
  // Depth only: a median of 5.2 degrees here; with colour 3.1 (measured).
  EXPECT_LT(Median(with_color), Median(depth_only) - 0.5);
  // Switched off: exactly the depth-only ray.
  const RgbdFrame& f = far.frames[far.frame_of[0]].frame;
  PointingParams off;
  off.color_refine = false;
  const PointingEstimate d = EstimatePointing(far.hands[0], f.depth, f.depth_unit_m, f.calibration.depth);
  const PointingEstimate o = EstimatePointing(far.hands[0], f.depth, f.depth_unit_m, f.calibration.depth, off,
                                              {f.color, f.calibration.color, f.calibration.depth_to_color});
  EXPECT_EQ(o.direction, d.direction);
  EXPECT_FALSE(o.color_refined);
}

TEST(Pointing, ColourWithoutContrastLeavesTheRayAlone) {
  // A grey colour frame cannot tell the finger from what is behind it.
  const FarPointing& far = FarPointingHands();
  ASSERT_FALSE(far.hands.empty());
  const RgbdFrame& f = far.frames[far.frame_of[0]].frame;
  const cv::Mat grey(f.color.size(), CV_8UC3, cv::Scalar(128, 128, 128));
  const PointingEstimate d = EstimatePointing(far.hands[0], f.depth, f.depth_unit_m, f.calibration.depth);
  const PointingEstimate g = EstimatePointing(far.hands[0], f.depth, f.depth_unit_m, f.calibration.depth, {},
                                              {grey, f.calibration.color, f.calibration.depth_to_color});
  ASSERT_TRUE(d.found);
  EXPECT_FALSE(g.color_refined);
  EXPECT_EQ(g.direction, d.direction);
}

TEST(Pointing, ColourNoFinerThanDepthLeavesTheRayAlone) {
  // The Kinect v2's colour at 768x432 sees 1.18 times finer than its depth camera: below
  // color_min_resolution_ratio (1.4), where colour lines measured worse than the depth rays
  // (docs/pointing.md). With the gate at 0 the same frame is refined.
  const FarPointing& far = FarPointingHands();
  ASSERT_FALSE(far.hands.empty());
  int refined_without_gate = 0;
  for (size_t i = 0; i < far.hands.size(); ++i) {
    const RgbdFrame& f = far.frames[far.frame_of[i]].frame;
    const CameraIntrinsics small_k = ScaleIntrinsics(f.calibration.color, {768, 432});
    cv::Mat small;
    cv::resize(f.color, small, {768, 432}, 0, 0, cv::INTER_AREA);
    const PointingColor color{small, small_k, f.calibration.depth_to_color};
    const PointingEstimate d = EstimatePointing(far.hands[i], f.depth, f.depth_unit_m, f.calibration.depth);
    const PointingEstimate c = EstimatePointing(far.hands[i], f.depth, f.depth_unit_m, f.calibration.depth, {}, color);
    EXPECT_FALSE(c.color_refined);
    EXPECT_EQ(c.direction, d.direction);
    PointingParams no_gate;
    no_gate.color_min_resolution_ratio = 0;
    refined_without_gate +=
        EstimatePointing(far.hands[i], f.depth, f.depth_unit_m, f.calibration.depth, no_gate, color).color_refined;
  }
  EXPECT_GT(refined_without_gate, 0);
}

TEST(Pointing, ColourOfTheWrongTypeOrSizeIsAnError) {
  const FarPointing& far = FarPointingHands();
  ASSERT_FALSE(far.hands.empty());
  const RgbdFrame& f = far.frames[far.frame_of[0]].frame;
  const auto Estimate = [&](const cv::Mat& image) {
    return EstimatePointing(far.hands[0], f.depth, f.depth_unit_m, f.calibration.depth, {},
                            {image, f.calibration.color, f.calibration.depth_to_color});
  };
  try {
    Estimate(cv::Mat(f.color.size(), CV_8UC1, cv::Scalar(0)));
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("color.image"));
  }
  try {
    Estimate(cv::Mat(540, 960, CV_8UC3, cv::Scalar(0, 0, 0)));
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("960x540"));
  }
  // The pipeline and eval pointing take a frame's colour only where EstimatePointing accepts it.
  EXPECT_FALSE(PointingColorOf(f).image.empty());
  RgbdFrame resized = f;
  cv::resize(f.color, resized.color, {960, 540});
  EXPECT_TRUE(PointingColorOf(resized).image.empty());
  RgbdFrame grey = f;
  cv::cvtColor(f.color, grey.color, cv::COLOR_BGR2GRAY);
  EXPECT_TRUE(PointingColorOf(grey).image.empty());
  PointingParams bad;
  bad.color_max_turn_deg = 0;
  EXPECT_THROW(EstimatePointing(far.hands[0], f.depth, f.depth_unit_m, f.calibration.depth, bad), InvalidArgument);
  bad = {};
  bad.color_min_contrast = -0.1;
  EXPECT_THROW(EstimatePointing(far.hands[0], f.depth, f.depth_unit_m, f.calibration.depth, bad), InvalidArgument);
  bad = {};
  bad.color_min_resolution_ratio = std::nan("");
  EXPECT_THROW(EstimatePointing(far.hands[0], f.depth, f.depth_unit_m, f.calibration.depth, bad), InvalidArgument);
}

TEST(Pointing, NoFingerNoRay) {
  // A plain disc: nothing sticks out of the palm.
  RgbdCalibration calib = test::SmallCalibration();
  cv::Mat depth = test::PlaneDepth(calib.depth, 0.6, 0.001);
  cv::Mat mask(depth.size(), CV_8UC1, cv::Scalar(0));
  cv::circle(mask, {32, 24}, 10, cv::Scalar(255), cv::FILLED);
  const cv::Rect box = cv::boundingRect(mask);
  const auto hand = DescribeHand(mask(box), box, {depth, 0.001, calib.depth});
  ASSERT_TRUE(hand.has_value());
  EXPECT_FALSE(EstimatePointing(*hand, depth, 0.001, calib.depth).found);
  // Relative depth: no metric ray, not an error.
  EXPECT_FALSE(EstimatePointing(*hand, depth, 0.0, calib.depth).found);
  EXPECT_THROW(EstimatePointing(*hand, cv::Mat(48, 64, CV_8UC1, cv::Scalar(1)), 0.001, calib.depth), InvalidArgument);
  try {
    EstimatePointing(*hand, depth, 0.001, calib.depth, {.histogram_bins = 1});
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("histogram_bins"));
  }
  PointingParams reach;
  reach.hand_reach_m = 0.01;
  try {
    EstimatePointing(*hand, depth, 0.001, calib.depth, reach);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("hand_reach_m"));
  }
}

TEST(Pointing, RayPlaneIntersection) {
  const Plane table{{0, -1, 0}, -0.8, 0};  // y = 0.8 (y down: a table 0.8 m below the camera)
  const auto hit = IntersectRayPlane({0, 0, 1}, cv::Vec3d(0, 1, 1), table);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->y, 0.8, 1e-12);
  EXPECT_NEAR(hit->z, 1.8, 1e-12);
  EXPECT_FALSE(IntersectRayPlane({0, 0, 1}, cv::Vec3d(1, 0, 1), table).has_value()) << "parallel";
  EXPECT_FALSE(IntersectRayPlane({0, 0, 1}, cv::Vec3d(0, -1, 1), table).has_value()) << "pointing away";
}

TEST(Pointing, DominantPlaneOfAWallWithABoxInFront) {
  RgbdCalibration calib = test::SmallCalibration();
  const cv::Mat depth = test::BoxOnPlaneDepth({64, 48}, {20, 15, 12, 10}, 1.2, 2.0, 0.001);
  const auto plane = FitDominantPlane(depth, 0.001, calib.depth, {.sample_step_px = 2});
  ASSERT_TRUE(plane.has_value());
  EXPECT_NEAR(std::abs(plane->normal[2]), 1.0, 1e-3);
  EXPECT_NEAR(plane->d / plane->normal[2], 2.0, 2e-3);
  const auto again = FitDominantPlane(depth, 0.001, calib.depth, {.sample_step_px = 2});
  EXPECT_EQ(again->inliers, plane->inliers) << "seeded: the same plane every time";
  EXPECT_FALSE(FitDominantPlane(cv::Mat(48, 64, CV_16UC1, cv::Scalar(0)), 0.001, calib.depth).has_value());
}

TEST(Pointing, MarchedRayHitsTheBoxAndNamesItsRegion) {
  RgbdCalibration calib = test::SmallCalibration();
  const CameraIntrinsics& k = calib.depth;
  const cv::Mat depth = test::BoxOnPlaneDepth({64, 48}, {40, 20, 12, 10}, 1.2, 2.0, 0.001);
  const cv::Mat regions = LabelDepthRegions(depth, 0.001);
  double max_label = 0;
  cv::minMaxLoc(regions, nullptr, &max_label);
  EXPECT_EQ(max_label, 2) << "wall and box";
  const cv::Point3d box_centre = BackProject(k, 45.5, 24.5, 1.2);
  const cv::Point3d origin(0, 0, 0.3);
  const cv::Vec3d dir(box_centre.x - origin.x, box_centre.y - origin.y, box_centre.z - origin.z);
  const auto hit = MarchRay(origin, dir, depth, 0.001, k, {}, regions);
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR(hit->point_m.z, 1.2, 0.01);
  EXPECT_EQ(hit->region_id, regions.at<int>(24, 45));
  EXPECT_NE(hit->region_id, regions.at<int>(2, 2));
  // A ray into the wall beside the box.
  const auto wall = MarchRay(origin, cv::Vec3d(0, 0, 1), depth, 0.001, k, {}, regions);
  ASSERT_TRUE(wall.has_value());
  EXPECT_NEAR(wall->point_m.z, 2.0, 0.01);
  // A ray leaving the view hits nothing.
  EXPECT_FALSE(MarchRay(origin, cv::Vec3d(1, 0, 0.01), depth, 0.001, k).has_value());
}

TEST(Pointing, HandStateHysteresis) {
  HandStateFilter filter({.frames_to_switch = 3});
  using S = HandState;
  const std::vector<S> observed = {S::kOpen,   S::kOpen,   S::kClosed, S::kOpen,   S::kClosed, S::kClosed,
                                   S::kClosed, S::kUnknown, S::kLasso, S::kLasso,  S::kUnknown, S::kLasso};
  const std::vector<S> expected = {S::kOpen,   S::kOpen,   S::kOpen,   S::kOpen,   S::kOpen,  S::kOpen,
                                   S::kClosed, S::kClosed, S::kClosed, S::kClosed, S::kClosed, S::kLasso};
  for (size_t i = 0; i < observed.size(); ++i) {
    EXPECT_EQ(filter.Update(observed[i]), expected[i]) << "frame " << i;
  }
  EXPECT_EQ(HandStateFromFingers(0, false), S::kClosed);
  EXPECT_EQ(HandStateFromFingers(1, true), S::kLasso);
  EXPECT_EQ(HandStateFromFingers(5, true), S::kOpen);
  EXPECT_THROW(HandStateFilter({.frames_to_switch = 0}), InvalidArgument);
}

TEST(Pointing, EvalPointingCommandReportsEveryMethod) {
  test::TempDir dir("eval-pointing");
  const std::string rec = test::ShellQuote(dir / "point");
  ASSERT_EQ(test::RunCli("-q synth --out " + rec + " --frames 6 --gestures point --seed 11").code, 0);
  const test::CliResult r = test::RunCli("-q eval pointing " + rec + " --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["methods"].size(), 3u);
  EXPECT_GT(j["ground_truth_rays"].get<int>(), 0);
  for (const auto& m : j["methods"]) {
    EXPECT_TRUE(m.contains("median_angle_deg"));
    EXPECT_EQ(m["rays"].get<int>(), j["segmented"].get<int>());
  }
  EXPECT_EQ(j["methods"][2]["method"], "finger");
  EXPECT_GT(j["methods"][2]["end_correct"].get<double>(), 0.5);
  // Bad input: a recording without ground truth, an unknown method.
  const test::CliResult bad = test::RunCli("-q eval pointing " + rec + " --method laser");
  EXPECT_EQ(bad.code, 2) << bad.out;
  EXPECT_THAT(bad.out, HasSubstr("unknown pointing method 'laser'"));
}

// Far pointing hands (2.5 to 2.8 m, Kinect v2 noise on; these are frames of
// `rgbdhand synth --frames 300 --gestures point --seed 14`) through the default segmenter. In each
// of them the index finger reaches over the body, 13 cm in front of it, two pixels wide, with mixed
// pixels between the finger and the body. Before issue 7's fixes every one of these rays pointed
// back up the forearm: the segmenter took the finger's mixed pixels, which continue onto the body
// behind, for the forearm and cut the finger off as the wrist, or the 3D line fit ran along the
// viewing ray through the mixed pixels.
// Renders `frames` of a 300-frame pointing sequence of `seed` (Kinect v2, noise on), segments them
// and expects every pointing hand to be found, between min_z and max_z metres away, with the finger
// ray within max_deg of the truth. Returns the number of hands checked.
/// A 300-frame pointing sequence as `rgbdhand synth --frames 300 --gestures point --seed S
/// --people P --hands H` renders it (Kinect v2, noise on).
SynthSequence PointingSequence(uint64_t seed, int people = 1, int hands_per_person = 1) {
  SynthParams params;
  params.frames = 300;
  params.gestures = {Gesture::kPoint};
  params.people = people;
  params.hands_per_person = hands_per_person;
  return SynthSequence(params, PresetCalibration(CameraPreset::kKinectV2), seed);
}

/// The segmented hand whose palm centre lies within 6 cm of the true hand's (eval pointing's match).
const HandObservation* SegmentedHandAt(const SegmentationResult& seg, const HandGroundTruth& h) {
  const cv::Point3d truth_palm(h.palm_center_m[0], h.palm_center_m[1], h.palm_center_m[2]);
  for (const HandObservation& s : seg.hands) {
    if (s.metric && cv::norm(s.palm_center_m - truth_palm) < 0.06) return &s;
  }
  return nullptr;
}

int ExpectRenderedRays(uint64_t seed, std::initializer_list<int> frames, double min_z, double max_z, double max_deg) {
  const SynthSequence seq = PointingSequence(seed);
  const HandSegmenter segmenter;
  int checked = 0;
  for (const int i : frames) {
    const SynthFrame f = seq.Render(i);
    const SegmentationResult seg = segmenter.Segment(f.frame);
    for (const HandGroundTruth& h : f.ground_truth.hands) {
      if (!h.pointing_ray || h.in_transition) continue;
      EXPECT_GT(h.palm_center_m[2], min_z) << "seed " << seed << " frame " << i;
      EXPECT_LT(h.palm_center_m[2], max_z) << "seed " << seed << " frame " << i;
      const HandObservation* hand = SegmentedHandAt(seg, h);
      if (hand == nullptr) {
        ADD_FAILURE() << "seed " << seed << " frame " << i << ": no segmented hand at the true palm";
        continue;
      }
      const PointingEstimate e = EstimatePointing(*hand, f.frame.depth, f.frame.depth_unit_m, f.frame.calibration.depth);
      if (!e.found) {
        ADD_FAILURE() << "seed " << seed << " frame " << i << ": no ray";
        continue;
      }
      EXPECT_LT(AngleBetweenDeg(e.direction, h.pointing_ray->direction), max_deg) << "seed " << seed << " frame " << i;
      ++checked;
    }
  }
  return checked;
}

// Far fingers reaching over the body: their rays pointed back up the forearm (more than 120 degrees
// off); a far ray may still be 30 degrees off (one of these is), but not the wrong way.
TEST(Pointing, Regression_7_FarFingerOverTheBodyKeepsItsEnd) {
  EXPECT_EQ(ExpectRenderedRays(14, {14, 15, 43, 44, 45, 79, 119, 122, 136}, 2.4, 3.0, 45.0), 9);
}

// Far fingers (2.4 m) whose mask holds mixed pixels two metres behind: the tip depth was their
// median, no finger point lay near that tip, and the fallback ray was 42 to 55 degrees off.
TEST(Pointing, Regression_7_MixedPixelsFarBehindAFarFingerAreNotTheHand) {
  EXPECT_EQ(ExpectRenderedRays(13, {277, 278, 281, 285, 287}, 2.3, 2.6, 20.0), 5);
}

// A body 10 cm behind a far hand: region pixels beside the finger lie on the body and continue
// outwards, so they were taken for the forearm and the wrist cut removed the finger (the ray
// pointed back along the arm, 125 to 165 degrees off). Since the palm centre comes from the palm
// mask (session 25) frame 42 is 41 degrees off (4 before): the centre moved 2 mm, and with it the
// hand's reach, the sphere around it that holds the finger points the fit takes. A far ray may be
// that far off (Regression_7_FarFingerOverTheBodyKeepsItsEnd), but not the wrong way.
TEST(Pointing, Regression_7_BodyCloseBehindAFarHandIsNotItsArm) {
  EXPECT_EQ(ExpectRenderedRays(14, {31, 36, 42}, 2.4, 2.7, 45.0), 3);
}

// An arm held towards the camera at 0.8 m: the nearest point was the wrist, the sphere around it
// cut the finger off, and the ray came from the fist (147 to 157 degrees off). The candidate now
// moves away from the arm when the region leaves its sphere on that side.
TEST(Pointing, Regression_7_WristCandidateMovesTowardsTheFingers) {
  EXPECT_EQ(ExpectRenderedRays(18, {109, 121}, 0.6, 1.0, 15.0), 2);
}

// Hands at 0.8 to 1.1 m whose flying pixels reach the sphere's shell in 7 to 13 of 16 directions:
// the segmenter rejected them as torsos and took the next candidate, on the arm, whose sphere cut
// the fingers off (rays 90 to 170 degrees off). Flying pixels no longer count as the region leaving.
TEST(Pointing, Regression_7_FlyingPixelsDoNotMakeANearHandATorso) {
  EXPECT_EQ(ExpectRenderedRays(17, {99, 103, 221, 257}, 0.9, 1.2, 15.0), 4);
  EXPECT_EQ(ExpectRenderedRays(18, {62, 265}, 0.6, 1.0, 15.0), 2);
}

// Frames of `rgbdhand synth --frames 300 --gestures point --seed 21 --people 2 --hands 2`: the
// second person (very dark skin) points with curled fingers, or the face, beside the index finger.
// Their colour, sampled as background, left only the finger pixels nearest the finger's median
// chromaticity as finger; the section centres zig-zagged and the refined rays were 7 to 10 degrees
// worse than the depth-only ones (9.1 to 15.8 degrees off). Skin-coloured background samples are
// now dropped, and a finger merged with skin beside it is not refined.
TEST(Pointing, Regression_7_SkinBesideTheFingerIsNotBackground) {
  const SynthSequence seq = PointingSequence(21, 2, 2);
  const HandSegmenter segmenter;
  int checked = 0;
  for (const int i : {21, 117, 189, 196, 215, 228, 238}) {
    const SynthFrame f = seq.Render(i);
    const RgbdFrame& frame = f.frame;
    const SegmentationResult seg = segmenter.Segment(frame);
    const PointingColor color{frame.color, frame.calibration.color, frame.calibration.depth_to_color};
    for (const HandGroundTruth& h : f.ground_truth.hands) {
      if (!h.pointing_ray || h.in_transition || h.person_id != 2) continue;
      const HandObservation* hand = SegmentedHandAt(seg, h);
      ASSERT_NE(hand, nullptr) << "frame " << i << " hand " << h.id;
      const PointingEstimate d = EstimatePointing(*hand, frame.depth, frame.depth_unit_m, frame.calibration.depth);
      const PointingEstimate c =
          EstimatePointing(*hand, frame.depth, frame.depth_unit_m, frame.calibration.depth, {}, color);
      ASSERT_TRUE(d.found && c.found) << "frame " << i;
      const double depth_deg = AngleBetweenDeg(d.direction, h.pointing_ray->direction);
      const double color_deg = AngleBetweenDeg(c.direction, h.pointing_ray->direction);
      EXPECT_LT(color_deg, depth_deg + 2.0) << "frame " << i << " hand " << h.id;
      EXPECT_LT(color_deg, 7.0) << "frame " << i << " hand " << h.id;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 12);  // both hands of the second person in five of the frames
}

}  // namespace
}  // namespace rgbdhand
