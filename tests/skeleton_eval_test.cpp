// SkeletonEvaluator (issue 11): people matched by mask IoU, per-joint errors, hands tied to the right
// person and side, on hand-built inputs with known answers.

#include <cmath>

#include <gtest/gtest.h>

#include "rgbdhand/error.h"
#include "rgbdhand/skeleton_eval.h"

namespace rgbdhand {
namespace {

constexpr int kW = 80, kH = 60;

/// Truth: person 1 on columns [0, 40), person 2 on [40, 80); hand 1 (person 1, right) and hand 2
/// (person 2, left) as 6x6 squares.
struct Scene {
  FrameGroundTruth truth;
  cv::Mat person_mask = cv::Mat::zeros(kH, kW, CV_8UC1);
  cv::Mat hand_mask = cv::Mat::zeros(kH, kW, CV_8UC1);
  Scene() {
    person_mask(cv::Rect(0, 0, 40, kH)).setTo(1);
    person_mask(cv::Rect(40, 0, 40, kH)).setTo(2);
    hand_mask(cv::Rect(10, 10, 6, 6)).setTo(1);
    hand_mask(cv::Rect(50, 10, 6, 6)).setTo(2);
    for (int id : {1, 2}) {
      PersonGroundTruth p;
      p.id = id;
      for (int j = 0; j < kBodyJointCount; ++j) {
        p.joints[static_cast<size_t>(j)].position_m = {id * 1.0, 0.1 * j, 2.0};
        p.joints[static_cast<size_t>(j)].visible = true;
      }
      p.joints[static_cast<size_t>(BodyJoint::kLeftElbow)].visible = false;
      truth.people.push_back(p);
    }
    HandGroundTruth h1;
    h1.id = 1, h1.person_id = 1, h1.side = HandSide::kRight, h1.mask_area_px = 36;
    HandGroundTruth h2;
    h2.id = 2, h2.person_id = 2, h2.side = HandSide::kLeft, h2.mask_area_px = 36;
    truth.hands = {h1, h2};
  }
};

Person FoundPerson(int id, cv::Rect box) {
  Person p;
  p.id = id;
  p.bbox_px = box;
  p.mask = cv::Mat(box.size(), CV_8UC1, cv::Scalar(255));
  p.area_px = box.area();
  return p;
}

HandObservation FoundHand(int id, cv::Rect box) {
  HandObservation h;
  h.id = id;
  h.bbox_px = box;
  h.mask = cv::Mat(box.size(), CV_8UC1, cv::Scalar(255));
  h.area_px = box.area();
  return h;
}

/// A skeleton of found person `found_id` whose joints sit `error_m` (along z) from truth person
/// `truth_id`'s.
Skeleton SkeletonNear(const Scene& s, int found_id, int truth_id, double error_m) {
  Skeleton sk;
  sk.person_id = found_id;
  for (int j = 0; j < kBodyJointCount; ++j) {
    const cv::Vec3d t = s.truth.people[static_cast<size_t>(truth_id - 1)].joints[static_cast<size_t>(j)].position_m;
    sk.joints[static_cast<size_t>(j)] = {.px = {1, 1}, .m = {t[0], t[1], t[2] + error_m}, .confidence = 0.9};
  }
  return sk;
}

TEST(SkeletonEval, MatchesPeopleByMaskAndMeasuresJointErrors) {
  const Scene s;
  SegmentationResult seg;
  seg.person_labels = cv::Mat::zeros(kH, kW, CV_8UC1);
  // Found person 1 covers truth person 2 (ids differ on purpose), found person 2 covers truth 1.
  seg.people = {FoundPerson(1, {40, 0, 40, kH}), FoundPerson(2, {0, 0, 38, kH})};
  SkeletonResult sk;
  sk.skeletons = {SkeletonNear(s, 1, 2, 0.03), SkeletonNear(s, 2, 1, 0.05)};
  sk.skeletons[1].joints[static_cast<size_t>(BodyJoint::kHead)].confidence = 0;  // head not found
  SkeletonEvaluator ev;
  ev.Add(s.truth, s.person_mask, s.hand_mask, seg, sk, 2.0);
  const SkeletonEvalReport r = ev.Report();
  EXPECT_EQ(r.frames, 1);
  EXPECT_EQ(r.people_truth, 2);
  EXPECT_EQ(r.people_found, 2);
  EXPECT_EQ(r.people_false, 0);
  EXPECT_EQ(r.people_found_by_count[2], 2);
  const JointErrorStats& head = r.joints[static_cast<size_t>(BodyJoint::kHead)];
  EXPECT_EQ(head.visible, 2);
  EXPECT_EQ(head.found, 1);
  EXPECT_NEAR(head.median_m, 0.03, 1e-12);
  const JointErrorStats& torso = r.joints[static_cast<size_t>(BodyJoint::kTorso)];
  EXPECT_EQ(torso.found, 2);
  EXPECT_NEAR(torso.mean_m, 0.04, 1e-12);
  EXPECT_NEAR(torso.p90_m, 0.05, 1e-12);
  EXPECT_EQ(r.joints[static_cast<size_t>(BodyJoint::kLeftElbow)].visible, 0);  // hidden in truth
  EXPECT_DOUBLE_EQ(r.ms_per_person_median, 1.0);
}

TEST(SkeletonEval, ScoresHandsByPersonAndSide) {
  const Scene s;
  SegmentationResult seg;
  seg.person_labels = cv::Mat::zeros(kH, kW, CV_8UC1);
  seg.people = {FoundPerson(1, {0, 0, 40, kH}), FoundPerson(2, {40, 0, 40, kH})};
  seg.hands = {FoundHand(1, {10, 10, 6, 6}), FoundHand(2, {50, 10, 6, 6}), FoundHand(3, {30, 40, 5, 5})};
  SkeletonResult sk;
  sk.skeletons = {SkeletonNear(s, 1, 1, 0), SkeletonNear(s, 2, 2, 0)};
  const cv::Vec3d nan3(kNaN, kNaN, kNaN);
  // Hand 1: right person, right side, arm along the true elbow-to-hand direction.
  const auto& p1 = s.truth.people[0].joints;
  const cv::Vec3d d1 = p1[static_cast<size_t>(BodyJoint::kRightHand)].position_m -
                       p1[static_cast<size_t>(BodyJoint::kRightElbow)].position_m;
  sk.hands.push_back({.hand_id = 1, .person_id = 1, .side = HandSide::kRight, .confidence = 1, .arm_direction = d1 / cv::norm(d1)});
  // Hand 2: right person, wrong side. Hand 3 lies on no true hand and is not scored.
  sk.hands.push_back({.hand_id = 2, .person_id = 2, .side = HandSide::kRight, .confidence = 1, .arm_direction = nan3});
  sk.hands.push_back({.hand_id = 3, .person_id = 1, .side = HandSide::kLeft, .confidence = 1, .arm_direction = nan3});
  SkeletonEvaluator ev;
  ev.Add(s.truth, s.person_mask, s.hand_mask, seg, sk, 1.0);
  SkeletonEvalReport r = ev.Report();
  EXPECT_EQ(r.hands_truth, 2);
  EXPECT_EQ(r.hands_matched, 2);
  EXPECT_EQ(r.hands_right_person, 2);
  EXPECT_EQ(r.hands_right_side, 1);
  EXPECT_EQ(r.hands_with_arm, 1);
  EXPECT_NEAR(r.arm_direction_median_deg, 0.0, 1e-6);

  // The same hands given to the other person: none right.
  sk.hands[0].person_id = 2;
  sk.hands[1].person_id = 1;
  SkeletonEvaluator ev2;
  ev2.Add(s.truth, s.person_mask, s.hand_mask, seg, sk, 1.0);
  r = ev2.Report();
  EXPECT_EQ(r.hands_matched, 2);
  EXPECT_EQ(r.hands_right_person, 0);
}

TEST(SkeletonEval, UnmatchedSkeletonsAreFalseAndSmallPeopleNotCounted) {
  Scene s;
  s.person_mask(cv::Rect(40, 0, 40, kH)).setTo(0);
  s.person_mask(cv::Rect(40, 0, 10, 10)).setTo(2);  // truth person 2: 100 px, below min_person_px
  SegmentationResult seg;
  seg.person_labels = cv::Mat::zeros(kH, kW, CV_8UC1);
  seg.people = {FoundPerson(1, {0, 0, 40, kH}), FoundPerson(2, {60, 20, 20, 20})};
  SkeletonResult sk;
  sk.skeletons = {SkeletonNear(s, 1, 1, 0), SkeletonNear(s, 2, 2, 0)};
  SkeletonEvaluator ev;
  ev.Add(s.truth, s.person_mask, s.hand_mask, seg, sk, 1.0);
  const SkeletonEvalReport r = ev.Report();
  EXPECT_EQ(r.people_truth, 1);
  EXPECT_EQ(r.people_found, 1);
  EXPECT_EQ(r.people_false, 1);
}

TEST(SkeletonEval, RejectsMismatchedMasksAndBadParams) {
  const Scene s;
  SegmentationResult seg;
  seg.person_labels = cv::Mat::zeros(kH, kW, CV_8UC1);
  SkeletonEvaluator ev;
  EXPECT_THROW(ev.Add(s.truth, cv::Mat::zeros(10, 10, CV_8UC1), s.hand_mask, seg, {}, 0), InvalidArgument);
  EXPECT_THROW(ev.Add(s.truth, s.person_mask, cv::Mat::zeros(kH, kW, CV_16UC1), seg, {}, 0), InvalidArgument);
  EXPECT_THROW(SkeletonEvaluator(SkeletonEvalParams{.min_person_px = 0}), InvalidArgument);
  EXPECT_THROW(SkeletonEvaluator(SkeletonEvalParams{.min_person_iou = 1.5}), InvalidArgument);
}

}  // namespace
}  // namespace rgbdhand
