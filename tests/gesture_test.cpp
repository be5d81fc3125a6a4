// Curve, fingers (threshold, Lasso), FEMD and moments on designed inputs (issue 6).

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

#include "gesture_test_support.h"
#include "rgbdhand/error.h"
#include "rgbdhand/hand_features.h"

namespace rgbdhand {
namespace {

using test::DesignedHand;
using test::MakeDesignedHand;

double AngleDiff(double a, double b) {
  double d = std::fmod(std::abs(a - b), 360.0);
  return std::min(d, 360.0 - d);
}

std::vector<double> TipImageAngles(const CenterDistanceCurve& c, const std::vector<FingerSegment>& s) {
  std::vector<double> out;
  for (const FingerSegment& f : s) {
    double a = std::atan2(-(f.tip_px.y - c.center_px.y), f.tip_px.x - c.center_px.x) * 180 / std::numbers::pi;
    out.push_back(a < 0 ? a + 360 : a);
  }
  return out;
}

void ExpectAngles(const std::vector<double>& got, std::vector<double> want, double tol_deg) {
  ASSERT_EQ(got.size(), want.size());
  for (double w : want) {
    double best = 1e9;
    for (double g : got) best = std::min(best, AngleDiff(g, w));
    EXPECT_LE(best, tol_deg) << "no tip near " << w << " deg";
  }
}

class GestureCurveFingers : public ::testing::TestWithParam<int> {};

TEST_P(GestureCurveFingers, DiscWithNFingersGivesNPeaksAtTheirAngles) {
  const int n = GetParam();
  const std::vector<double> all = {165, 125, 95, 65, 30};
  DesignedHand d;
  d.finger_angles_deg.assign(all.begin(), all.begin() + n);
  const HandObservation hand = MakeDesignedHand(d);
  const CenterDistanceCurve curve = ComputeCenterDistanceCurve(hand);
  ASSERT_EQ(curve.distance.size(), 360u);
  EXPECT_NEAR(curve.wrist_angle_deg, 270, 1e-6);
  // Peaks: runs of the curve above 2 palm radii, each with its maximum at the finger's length.
  int peaks = 0;
  for (size_t i = 0; i < curve.distance.size(); ++i) {
    if (curve.distance[i] <= 2.0 || (i > 0 && curve.distance[i - 1] > 2.0)) continue;
    ++peaks;
    double top = 0;
    for (size_t k = i; k < curve.distance.size() && curve.distance[k] > 2.0; ++k) top = std::max(top, curve.distance[k]);
    EXPECT_NEAR(top, d.finger_length_px / d.radius_px, 0.1);
  }
  EXPECT_EQ(peaks, n);
  // The wrist cut leaves a gap around angle 0.
  EXPECT_FALSE(curve.filled.front());
  EXPECT_FALSE(curve.filled.back());
  for (FingerMethod m : {FingerMethod::kThreshold, FingerMethod::kLasso}) {
    const std::vector<FingerSegment> f = FindFingers(curve, FingerParams{.method = m});
    SCOPED_TRACE(ToString(m));
    ExpectAngles(TipImageAngles(curve, f), d.finger_angles_deg, 3.0);
    const std::vector<Fingertip> tips = MakeFingertips(curve, f, hand, HandDepth{});
    for (const Fingertip& t : tips) {
      EXPECT_NEAR(cv::norm(t.px - d.center), d.finger_length_px, 3.0);
      EXPECT_NEAR(t.length, d.finger_length_px / d.radius_px - 1, 0.1);
      EXPECT_TRUE(std::isnan(t.m.x));  // no metric depth
    }
  }
}
INSTANTIATE_TEST_SUITE_P(GestureCounts, GestureCurveFingers, ::testing::Values(0, 1, 2, 3, 4, 5));

// Issue 6: the tips of touching fingers between two notches. Three touching fingers and a thumb:
// the Lasso's rope hangs on the thumb alone; the block pass adds the touching fingers whose tips
// stand between notches at least block_ratio as far out as the thumb's, each at a designed cap end.
TEST(GestureTouchingFingers, TipsBetweenNotchesBesideAnAcceptedFinger) {
  DesignedHand d;
  d.finger_width_px = 18;
  d.rotation_deg = 37;
  d.touching_lengths_px = {88, 98, 94};
  d.finger_angles_deg = {160};
  const CenterDistanceCurve curve = ComputeCenterDistanceCurve(MakeDesignedHand(d));
  ASSERT_EQ(FindFingers(curve, FingerParams{.block_ratio = 0}).size(), 1u);
  const std::vector<FingerSegment> fingers = FindFingers(curve, FingerParams{});
  EXPECT_GE(fingers.size(), 3u);
  const cv::Point2d u = test::Dir(90 + d.rotation_deg), v(-u.y, u.x);
  std::vector<cv::Point2d> ends = {d.center + d.finger_length_px * test::Dir(160 + d.rotation_deg)};
  for (size_t k = 0; k < d.touching_lengths_px.size(); ++k) {
    ends.push_back(d.center + ((double(k) - 1.0) * d.finger_width_px) * v + d.touching_lengths_px[k] * u);
  }
  for (const FingerSegment& s : fingers) {
    double best = 1e9;
    for (const cv::Point2d& e : ends) best = std::min(best, cv::norm(s.tip_px - e));
    EXPECT_LE(best, d.finger_width_px) << s.tip_px;
  }
}

// Issue 6: fingers held together (a flat hand, "four") make one wide pillar. With split_wide the
// Lasso splits it by the finger width: a disc with N touching fingers counts N, each tip near its
// finger's cap; without it the block is not counted as N.
// (Two touching fingers are about a rope wide: the first pass takes them as one finger.)
class GestureTouchingFingers : public ::testing::TestWithParam<int> {};

TEST_P(GestureTouchingFingers, Regression_6_DiscWithNTouchingFingersCountsN) {
  const int n = GetParam();
  const std::vector<double> lengths = {88, 98, 94, 84};
  for (double rotation : {0.0, 37.0}) {
    SCOPED_TRACE(rotation);
    DesignedHand d;
    d.finger_width_px = 18;  // 0.45 palm radii
    d.rotation_deg = rotation;
    d.touching_lengths_px.assign(lengths.begin(), lengths.begin() + n);
    const HandObservation hand = MakeDesignedHand(d);
    const CenterDistanceCurve curve = ComputeCenterDistanceCurve(hand);
    const std::vector<FingerSegment> plain = FindFingers(curve, FingerParams{});
    EXPECT_NE(static_cast<int>(plain.size()), n) << "the block should not count without the split";
    const std::vector<FingerSegment> split = FindFingers(curve, FingerParams{.split_wide = true});
    ASSERT_EQ(static_cast<int>(split.size()), n);
    // Each designed cap end has a tip within one finger width.
    const cv::Point2d u = test::Dir(90 + rotation), v(-u.y, u.x);
    for (int k = 0; k < n; ++k) {
      const cv::Point2d cap_end = d.center + ((k - 0.5 * (n - 1)) * d.finger_width_px) * v + lengths[k] * u;
      double best = 1e9;
      for (const FingerSegment& s : split) best = std::min(best, cv::norm(s.tip_px - cap_end));
      EXPECT_LE(best, d.finger_width_px) << "finger " << k;
    }
  }
}
INSTANTIATE_TEST_SUITE_P(GestureCounts, GestureTouchingFingers, ::testing::Values(3, 4));

// The split leaves separate fingers and a fist-free palm alone.
TEST(GestureTouchingFingers, SplitKeepsSpreadFingersAndNoFingers) {
  for (int n : {0, 1, 3, 5}) {
    const std::vector<double> all = {165, 125, 95, 65, 30};
    DesignedHand d;
    d.finger_angles_deg.assign(all.begin(), all.begin() + n);
    const CenterDistanceCurve curve = ComputeCenterDistanceCurve(MakeDesignedHand(d));
    EXPECT_EQ(static_cast<int>(FindFingers(curve, FingerParams{.split_wide = true}).size()), n);
  }
}

TEST(GestureCurve, RotatedHandKeepsItsCurve) {
  DesignedHand d;
  d.finger_angles_deg = {125, 95, 30};
  const CenterDistanceCurve a = ComputeCenterDistanceCurve(MakeDesignedHand(d));
  d.rotation_deg = 40;
  const CenterDistanceCurve b = ComputeCenterDistanceCurve(MakeDesignedHand(d));
  const auto fa = FindFingersLasso(a, {}), fb = FindFingersLasso(b, {});
  ASSERT_EQ(fa.size(), 3u);
  ASSERT_EQ(fb.size(), 3u);
  for (size_t i = 0; i < 3; ++i) EXPECT_LE(std::abs(fa[i].tip - fb[i].tip), 3);
}

TEST(GestureCurve, LassoIgnoresNoiseSpikesThresholdDoesNot) {
  DesignedHand d;
  d.finger_angles_deg = {125, 65};
  // Designed noise: 1 px wide spikes, 1.2 palm radii long, out of the palm beside and between fingers.
  d.spike_angles_deg = {345, 20, 95, 195};
  const CenterDistanceCurve curve = ComputeCenterDistanceCurve(MakeDesignedHand(d));
  const FingerParams p;
  const auto lasso = FindFingersLasso(curve, p);
  const auto thr = FindFingersThreshold(curve, FingerParams{.max_fingers = 10});
  ExpectAngles(TipImageAngles(curve, lasso), d.finger_angles_deg, 3.0);
  std::string angles;
  for (double a : TipImageAngles(curve, thr)) angles += " " + std::to_string(a);
  EXPECT_EQ(thr.size(), 6u) << angles;  // the threshold takes every spike for a finger
}

TEST(GestureCurve, EmptyWithoutContourAndRejectsBadParams) {
  HandObservation h;
  EXPECT_TRUE(ComputeCenterDistanceCurve(h).empty());
  EXPECT_TRUE(FindFingers(ComputeCenterDistanceCurve(h), {}).empty());
  EXPECT_THROW(ComputeCenterDistanceCurve(h, CurveParams{.step_deg = 0}), InvalidArgument);
  EXPECT_THROW(FindFingersLasso(CenterDistanceCurve{}, FingerParams{.rope_length = -1}), InvalidArgument);
}

TEST(GestureCurve, InputIsNotModified) {
  DesignedHand d;
  d.finger_angles_deg = {95};
  const HandObservation h = MakeDesignedHand(d);
  const cv::Mat before = h.mask.clone();
  const HandObservation out = AddFingertips(h, HandDepth{});
  EXPECT_EQ(cv::countNonZero(before != h.mask), 0);
  EXPECT_EQ(out.finger_count, 1);
  EXPECT_EQ(h.finger_count, 0);
}

TEST(GestureFingertips, MetricTipIsBackProjected) {
  DesignedHand d;
  d.finger_angles_deg = {95};
  const HandObservation h = MakeDesignedHand(d);
  HandDepth depth;
  depth.depth = cv::Mat(d.size, CV_16UC1, cv::Scalar(800));  // 0.8 m everywhere
  depth.depth_unit_m = 0.001;
  depth.intrinsics.fx = depth.intrinsics.fy = 500;
  depth.intrinsics.cx = 160;
  depth.intrinsics.cy = 160;
  const HandObservation out = AddFingertips(h, depth);
  ASSERT_EQ(out.fingertips.size(), 1u);
  const Fingertip& t = out.fingertips[0];
  EXPECT_NEAR(t.m.z, 0.8, 1e-9);
  EXPECT_NEAR(t.m.x, 0.8 * (t.px.x - 160) / 500, 1e-9);
  EXPECT_NEAR(t.m.y, 0.8 * (t.px.y - 160) / 500, 1e-9);
  EXPECT_NEAR(t.angle_deg, 95, 3);
}

// Issue 6: a hole in the depth at the tip (or a tip nearer than the sensor's range) takes the depth of
// the finger behind it instead of leaving the tip without metres.
TEST(GestureFingertips, TipWithoutReadingTakesItsFingersDepth) {
  DesignedHand d;
  d.finger_angles_deg = {95};
  const HandObservation h = MakeDesignedHand(d);
  HandDepth depth;
  depth.depth = cv::Mat(d.size, CV_16UC1, cv::Scalar(800));
  depth.depth_unit_m = 0.001;
  depth.intrinsics.fx = depth.intrinsics.fy = 500;
  depth.intrinsics.cx = depth.intrinsics.cy = 160;
  const Fingertip tip = AddFingertips(h, depth).fingertips.at(0);
  // The finger's end at 0.7 m, and no reading within 7 px of the tip.
  depth.depth(cv::Rect(0, 0, d.size.width, cvRound(tip.px.y) + 14)).setTo(cv::Scalar(700));
  cv::circle(depth.depth, cv::Point(cvRound(tip.px.x), cvRound(tip.px.y)), 7, cv::Scalar(0), cv::FILLED);
  const HandObservation out = AddFingertips(h, depth);
  ASSERT_EQ(out.fingertips.size(), 1u);
  EXPECT_NEAR(out.fingertips[0].m.z, 0.7, 1e-9);  // the finger's readings nearest the tip
  EXPECT_NEAR(out.fingertips[0].px.x, tip.px.x, 1e-9);
  EXPECT_FALSE(out.fingertips[0].clipped);
  // A hand with no reading at all has no tip in metres.
  depth.depth.setTo(cv::Scalar(0));
  EXPECT_TRUE(std::isnan(AddFingertips(h, depth).fingertips.at(0).m.z));
}

// Issue 6: a finger that runs out of the image still counts, but its point on the border is marked
// clipped (it is not the fingertip).
TEST(GestureFingertips, FingerLeavingTheImageIsClipped) {
  DesignedHand d;
  d.finger_angles_deg = {95, 30};
  d.finger_length_px = 95;
  HandDepth depth;
  depth.depth = cv::Mat(d.size, CV_16UC1, cv::Scalar(800));
  depth.depth_unit_m = 0.001;
  depth.intrinsics.fx = depth.intrinsics.fy = 500;
  depth.intrinsics.cx = depth.intrinsics.cy = 160;
  const HandObservation inside = AddFingertips(MakeDesignedHand(d), depth);
  ASSERT_EQ(inside.finger_count, 2);
  for (const Fingertip& t : inside.fingertips) EXPECT_FALSE(t.clipped) << t.px;
  d.center.y = 80;  // the finger at 95 degrees now ends above the image (row 80 - 95 sin 95 < 0)
  const HandObservation cut = AddFingertips(MakeDesignedHand(d), depth);
  ASSERT_EQ(cut.finger_count, 2);
  int clipped = 0;
  for (const Fingertip& t : cut.fingertips) {
    clipped += t.clipped;
    if (t.clipped) EXPECT_LT(t.px.y, 1.0);
    else EXPECT_NEAR(t.angle_deg, 30, 5);
  }
  EXPECT_EQ(clipped, 1);
}

TEST(GestureFemd, SelfDistanceIsZeroAndGrowsWithMissingFingers) {
  DesignedHand d;
  d.finger_angles_deg = {165, 125, 95, 65, 30};
  const CenterDistanceCurve curve = ComputeCenterDistanceCurve(MakeDesignedHand(d));
  const FemdSignature five = MakeFemdSignature(curve, FindFingersLasso(curve, {}));
  ASSERT_EQ(five.size(), 5u);
  EXPECT_NEAR(Femd(five, five), 0.0, 1e-6);
  FemdSignature four = five;
  four.erase(four.begin() + 2);
  FemdSignature three = four;
  three.erase(three.begin());
  const double d4 = Femd(five, four), d3 = Femd(five, three);
  EXPECT_GT(d4, 0.0);
  EXPECT_GT(d3, d4);
  EXPECT_NEAR(Femd(five, four), Femd(four, five), 1e-6);
  EXPECT_NEAR(Femd({}, {}), 0.0, 1e-12);
  EXPECT_GT(Femd(five, {}), d3);
  // A finger moved: only E_move grows.
  FemdSignature moved = five;
  moved[0].begin_deg += 30;
  moved[0].end_deg += 30;
  EXPECT_GT(Femd(five, moved), 0.0);
  EXPECT_NEAR(Femd(five, moved, FemdParams{.beta = 0}), 0.0, 1e-6);
}

TEST(GestureMoments, InvariantToRotationAndTranslation) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 1);
  std::exponential_distribution<double> e(1.0);
  std::vector<cv::Point3d> pts;
  for (int i = 0; i < 2000; ++i) pts.emplace_back(3 * e(rng), 1.5 * n(rng) + 0.3 * e(rng), 0.4 * n(rng));
  const std::vector<double> a = CentralMoments3d(pts);
  cv::Mat rvec = (cv::Mat_<double>(3, 1) << 0.7, -1.1, 2.0), rot;
  cv::Rodrigues(rvec, rot);
  const cv::Matx33d r(rot);
  std::vector<cv::Point3d> moved;
  for (const cv::Point3d& p : pts) {
    const cv::Vec3d q = r * cv::Vec3d(p.x, p.y, p.z) + cv::Vec3d(5, -2, 10);
    moved.emplace_back(q[0], q[1], q[2]);
  }
  const std::vector<double> b = CentralMoments3d(moved);
  ASSERT_EQ(a.size(), size_t(kMomentFeatureCount));
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-6) << "feature " << i;
  // Not trivially constant: a different shape gives different moments.
  std::vector<cv::Point3d> other;
  for (int i = 0; i < 2000; ++i) other.emplace_back(n(rng), n(rng), n(rng));
  const std::vector<double> c = CentralMoments3d(other);
  double diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff += std::abs(a[i] - c[i]);
  EXPECT_GT(diff, 0.5);
  EXPECT_EQ(CentralMoments3d({}), std::vector<double>(kMomentFeatureCount, 0.0));
}

}  // namespace
}  // namespace rgbdhand
