// Skeleton estimator (issue 11): joints against the exact geometry of the synthetic person, hand
// assignment, contract violations, relative depth, the extended distance transform, the cascade
// loader and determinism.

#include <cmath>
#include <map>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/error.h"
#include "rgbdhand/segmentation.h"
#include "rgbdhand/skeleton.h"
#include "rgbdhand/skeleton_io.h"
#include "rgbdhand/synth.h"

namespace rgbdhand {
namespace {

// Joint truth of a synthetic person: the ground truth's joints (PersonJointPositions) and which
// arms are raised (the scene's hands).
struct Truth {
  bool ok = false;
  std::array<cv::Vec3d, kBodyJointCount> m{};
  std::array<bool, 2> raised{false, false};  // index 0 = left
  const cv::Vec3d& operator[](BodyJoint j) const { return m[static_cast<size_t>(j)]; }
};

Truth TruthOf(const SynthFrame& f, int pid) {
  Truth t;
  for (const PersonGroundTruth& p : f.ground_truth.people) {
    if (p.id != pid) continue;
    for (size_t j = 0; j < t.m.size(); ++j) t.m[j] = p.joints[j].position_m;
    t.ok = true;
  }
  for (const HandGroundTruth& h : f.ground_truth.hands)
    if (h.person_id == pid) t.raised[h.side == HandSide::kLeft ? 0 : 1] = true;
  return t;
}

double Error(const Skeleton& s, const Truth& t, BodyJoint j) {
  const cv::Point3d& e = s[j].m;
  return cv::norm(cv::Vec3d(e.x, e.y, e.z) - t[j]);
}

// The ground-truth id under most of a mask (bbox_px places it in the label image).
int Majority(const cv::Mat& labels, const cv::Rect& bbox, const cv::Mat& mask) {
  std::map<int, int> votes;
  for (int r = 0; r < mask.rows; ++r)
    for (int c = 0; c < mask.cols; ++c)
      if (mask.at<uint8_t>(r, c)) ++votes[labels.at<uint8_t>(r + bbox.y, c + bbox.x)];
  int best = 0, n = 0;
  for (const auto& [id, count] : votes)
    if (id != 0 && count > n) {
      best = id;
      n = count;
    }
  return best;
}

struct Case {
  SynthFrame frame;
  SegmentationResult seg;
};

Case MakeCase(int people, int hands, double depth_m, uint64_t seed) {
  SynthParams sp;
  sp.frames = 1;
  sp.people = people;
  sp.hands_per_person = hands;
  sp.noise = NoDepthNoise();
  sp.motion = MotionMode::kStatic;
  sp.person_min_depth_m = depth_m - 0.1;
  sp.person_max_depth_m = depth_m + 0.1;
  const SynthSequence seq(sp, PresetCalibration(CameraPreset::kKinectV2), seed);
  Case c{seq.Render(0), {}};
  c.seg = HandSegmenter().Segment(c.frame.frame);
  return c;
}

const Case& OnePerson() {
  static const Case c = MakeCase(1, 1, 2.0, 5);
  return c;
}

const Case& TwoPeopleTwoHands() {
  static const Case c = MakeCase(2, 2, 2.2, 9);
  return c;
}

TEST(Skeleton, NoiseFreePersonAt2mHeadShouldersTorso) {
  const Case& c = OnePerson();
  ASSERT_EQ(c.seg.people.size(), 1u);
  const SkeletonResult r = SkeletonEstimator().Estimate(c.frame.frame, c.seg);
  ASSERT_EQ(r.skeletons.size(), 1u);
  const Truth t = TruthOf(c.frame, 1);
  ASSERT_TRUE(t.ok);
  const Skeleton& s = r.skeletons[0];
  EXPECT_LT(Error(s, t, BodyJoint::kHead), 0.04);
  EXPECT_LT(Error(s, t, BodyJoint::kNeck), 0.05);
  EXPECT_LT(Error(s, t, BodyJoint::kLeftShoulder), 0.05);
  EXPECT_LT(Error(s, t, BodyJoint::kRightShoulder), 0.05);
  EXPECT_LT(Error(s, t, BodyJoint::kTorso), 0.06);
  EXPECT_GT(s.confidence, 0.5);
  for (BodyJoint j : AllBodyJoints()) {
    EXPECT_TRUE(s[j].found()) << ToString(j);
  }
}

TEST(Skeleton, RaisedHandElbowWithinTarget) {
  const Case& c = OnePerson();
  ASSERT_EQ(c.seg.hands.size(), 1u);
  const SkeletonResult r = SkeletonEstimator().Estimate(c.frame.frame, c.seg);
  ASSERT_EQ(r.skeletons.size(), 1u);
  const Truth t = TruthOf(c.frame, 1);
  ASSERT_TRUE(t.raised[1]);  // the first raised hand is the right one
  const Skeleton& s = r.skeletons[0];
  EXPECT_LT(Error(s, t, BodyJoint::kRightHand), 0.05);
  EXPECT_LT(Error(s, t, BodyJoint::kRightWrist), 0.05);
  EXPECT_LT(Error(s, t, BodyJoint::kRightElbow), 0.08);
  // Hanging left arm from the silhouette and proportions.
  EXPECT_LT(Error(s, t, BodyJoint::kLeftElbow), 0.08);
  EXPECT_LT(Error(s, t, BodyJoint::kLeftHand), 0.08);
  ASSERT_EQ(r.hands.size(), 1u);
  const cv::Vec3d dir = r.hands[0].arm_direction;
  EXPECT_NEAR(cv::norm(dir), 1.0, 1e-9);
  const cv::Vec3d truth_dir = t[BodyJoint::kRightHand] - t[BodyJoint::kRightElbow];
  EXPECT_GT(dir.dot(truth_dir / cv::norm(truth_dir)), std::cos(25 * CV_PI / 180));
}

TEST(Skeleton, AssignsHandsToPersonAndSideTwoPeople) {
  const Case& c = TwoPeopleTwoHands();
  const SkeletonResult r = SkeletonEstimator().Estimate(c.frame.frame, c.seg);
  ASSERT_EQ(r.hands.size(), c.seg.hands.size());
  ASSERT_GE(c.seg.hands.size(), 3u);
  std::map<int, int> seg_to_gt;
  for (const Person& p : c.seg.people) seg_to_gt[p.id] = Majority(c.frame.person_mask, p.bbox_px, p.mask);
  int left = 0, right = 0, matched = 0;
  for (size_t i = 0; i < c.seg.hands.size(); ++i) {
    const HandObservation& h = c.seg.hands[i];
    const int gt_id = Majority(c.frame.hand_mask, h.bbox_px, h.mask);
    const HandGroundTruth* g = nullptr;
    for (const HandGroundTruth& x : c.frame.ground_truth.hands)
      if (x.id == gt_id) g = &x;
    if (g == nullptr) continue;  // a false hand of the segmentation (a forearm)
    ++matched;
    EXPECT_EQ(r.hands[i].hand_id, h.id);
    EXPECT_EQ(seg_to_gt[r.hands[i].person_id], g->person_id) << "hand " << h.id;
    EXPECT_EQ(r.hands[i].side, g->side) << "hand " << h.id;
    EXPECT_GT(r.hands[i].confidence, 0);
    (g->side == HandSide::kLeft ? left : right)++;
  }
  EXPECT_GE(matched, 3);
  EXPECT_GE(left, 1);
  EXPECT_GE(right, 1);
  for (const Skeleton& s : r.skeletons) {
    EXPECT_FALSE(s.hand_ids.empty());
  }
}

TEST(Skeleton, EmptySegmentationGivesNoSkeletons) {
  const Case& c = OnePerson();
  const SkeletonResult r = SkeletonEstimator().Estimate(c.frame.frame, SegmentationResult{});
  EXPECT_TRUE(r.skeletons.empty());
  EXPECT_TRUE(r.hands.empty());
}

TEST(Skeleton, SizeMismatchAndWrongTypesThrow) {
  const Case& c = OnePerson();
  const SkeletonEstimator est;
  SegmentationResult bad = c.seg;
  bad.person_labels = cv::Mat(10, 10, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(est.Estimate(c.frame.frame, bad), InvalidArgument);
  bad = c.seg;
  bad.people[0].mask = cv::Mat(3, 3, CV_8UC1, cv::Scalar(255));
  try {
    est.Estimate(c.frame.frame, bad);
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("mask"), std::string::npos) << e.what();
  }
  RgbdFrame f = c.frame.frame;
  f.depth.convertTo(f.depth, CV_32F);
  EXPECT_THROW(est.Estimate(f, c.seg), InvalidArgument);
  f = c.frame.frame;
  f.depth = f.depth(cv::Rect(0, 0, 100, 100)).clone();
  EXPECT_THROW(est.Estimate(f, c.seg), InvalidArgument);
}

TEST(Skeleton, RelativeDepthGivesPixelsAndNaNMetres) {
  const Case& c = OnePerson();
  RgbdFrame f = c.frame.frame;
  f.depth_unit_m = 0;
  // The relative segmentation's own people (no crash, no metres) ...
  const SegmentationResult rel_seg = HandSegmenter().Segment(f);
  for (const Skeleton& s : SkeletonEstimator().Estimate(f, rel_seg).skeletons)
    for (BodyJoint j : AllBodyJoints()) {
      EXPECT_TRUE(std::isnan(s[j].m.z)) << ToString(j);
    }
  // ... and the person of the metric segmentation seen with relative depth: pixels only.
  const SkeletonResult r = SkeletonEstimator().Estimate(f, c.seg);
  ASSERT_EQ(r.skeletons.size(), 1u);
  const Truth t = TruthOf(c.frame, 1);
  const Skeleton& s = r.skeletons[0];
  for (BodyJoint j : AllBodyJoints()) {
    EXPECT_TRUE(std::isfinite(s[j].px.x) && std::isfinite(s[j].px.y)) << ToString(j);
    EXPECT_TRUE(std::isnan(s[j].m.x) && std::isnan(s[j].m.z)) << ToString(j);
  }
  // The head pixel lands on the true head (a few pixels at 2 m).
  const cv::Point2d head = Project(f.calibration.depth, cv::Point3d(t[BodyJoint::kHead]));
  EXPECT_LT(cv::norm(s[BodyJoint::kHead].px - head), 8.0);
  for (const HandAssignment& a : r.hands) {
    EXPECT_TRUE(std::isnan(a.arm_direction[0]));
  }
}

TEST(Skeleton, ExtendedDistanceTransformMatchesFormula) {
  cv::Mat mask(5, 7, CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(1, 1, 5, 3)).setTo(255);
  cv::Mat dt;
  cv::distanceTransform(mask, dt, cv::DIST_L2, 3);
  cv::Mat depth(5, 7, CV_16UC1, cv::Scalar(2000));
  depth.at<uint16_t>(2, 2) = 1500;
  depth.at<uint16_t>(2, 4) = 2600;
  depth.at<uint16_t>(3, 3) = 0;  // no reading: EDT = DT
  const double mu = 2000;
  const cv::Mat edt = ExtendedDistanceTransform(dt, depth, mu);
  ASSERT_EQ(edt.type(), CV_32FC1);
  for (int r = 0; r < 5; ++r)
    for (int c = 0; c < 7; ++c) {
      const double d = depth.at<uint16_t>(r, c);
      const double expected = d > 0 ? dt.at<float>(r, c) * (1 + std::abs(d - mu) / mu) : dt.at<float>(r, c);
      EXPECT_NEAR(edt.at<float>(r, c), expected, 1e-5) << r << "," << c;
    }
  EXPECT_NEAR(edt.at<float>(2, 2), dt.at<float>(2, 2) * 1.25, 1e-5);
  EXPECT_NEAR(edt.at<float>(2, 4), dt.at<float>(2, 4) * 1.3, 1e-5);
  EXPECT_THROW(ExtendedDistanceTransform(dt, depth, 0), InvalidArgument);
  EXPECT_THROW(ExtendedDistanceTransform(dt, depth(cv::Rect(0, 0, 3, 3)), mu), InvalidArgument);
}

TEST(Skeleton, LoadHaarUpperBodyDetectorMissingFileThrowsIoError) {
  const std::string path = "/nonexistent/dir/upperbody.xml";
  try {
    LoadHaarUpperBodyDetector(path);
    FAIL() << "no throw";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(Skeleton, ParamsAreValidated) {
  EXPECT_TRUE(SkeletonParams{}.Validate().empty());
  EXPECT_THROW(SkeletonEstimator(SkeletonParams{.open_px = 20}), InvalidArgument);
  EXPECT_THROW(SkeletonEstimator(SkeletonParams{.upper_body_scale_tolerance = 1.5}), InvalidArgument);
  // A detector source without a detector.
  EXPECT_THROW(SkeletonEstimator(SkeletonParams{.upper_body = UpperBodySource::kDepth}), InvalidArgument);
  EXPECT_EQ(UpperBodySourceFromString(ToString(UpperBodySource::kColor)), UpperBodySource::kColor);
  EXPECT_FALSE(UpperBodySourceFromString("nope"));
}

TEST(Skeleton, HaarDetectorRunsOnDepthRendering) {
  std::shared_ptr<UpperBodyDetector> det;
  try {
    det = LoadHaarUpperBodyDetector();
  } catch (const IoError&) {
    GTEST_SKIP() << "opencv-data not installed";
  }
  const Case& c = OnePerson();
  const SkeletonEstimator with(SkeletonParams{.upper_body = UpperBodySource::kDepth}, det);
  const SkeletonResult a = with.Estimate(c.frame.frame, c.seg);
  const SkeletonResult b = SkeletonEstimator().Estimate(c.frame.frame, c.seg);
  ASSERT_EQ(a.skeletons.size(), 1u);
  // The detector only confirms; the joints do not depend on it.
  for (BodyJoint j : AllBodyJoints()) {
    EXPECT_EQ(a.skeletons[0][j].px, b.skeletons[0][j].px) << ToString(j);
  }
  if (a.skeletons[0].upper_body_detected) {
    EXPECT_FALSE(a.skeletons[0].upper_body_px.empty());
  }
}

TEST(Skeleton, DeterministicAndInputUnchanged) {
  const Case& c = TwoPeopleTwoHands();
  const cv::Mat depth_before = c.frame.frame.depth.clone();
  const SkeletonEstimator est;
  const SkeletonResult a = est.Estimate(c.frame.frame, c.seg);
  const SkeletonResult b = est.Estimate(c.frame.frame, c.seg);
  ASSERT_EQ(a.skeletons.size(), b.skeletons.size());
  for (size_t i = 0; i < a.skeletons.size(); ++i)
    for (BodyJoint j : AllBodyJoints()) {
      const JointEstimate& x = a.skeletons[i][j];
      const JointEstimate& y = b.skeletons[i][j];
      EXPECT_EQ(x.px, y.px);
      EXPECT_EQ(x.m, y.m);
      EXPECT_EQ(x.confidence, y.confidence);
    }
  ASSERT_EQ(a.hands.size(), b.hands.size());
  for (size_t i = 0; i < a.hands.size(); ++i) {
    EXPECT_EQ(a.hands[i].person_id, b.hands[i].person_id);
    EXPECT_EQ(a.hands[i].side, b.hands[i].side);
  }
  EXPECT_EQ(cv::norm(depth_before, c.frame.frame.depth, cv::NORM_INF), 0);
}

}  // namespace
}  // namespace rgbdhand
