// Segmentation (issue 5): people, hand candidates, the five methods, skin fusion, the CLI.

#include "rgbdhand/segmentation.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/error.h"
#include "rgbdhand/hand_json.h"
#include "rgbdhand/synth.h"
#include "segmentation/seg_internal.h"
#include "support/cli_runner.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

// Kinect v2 depth (512x424) with a small colour image, so frames render fast.
RgbdCalibration FastKinect() {
  RgbdCalibration c = PresetCalibration(CameraPreset::kKinectV2);
  c.color = ScaleIntrinsics(c.color, {240, 135});
  return c;
}

SynthParams Scene(int hands, int people, double min_m = 1.2, double max_m = 1.8) {
  SynthParams p;
  p.frames = 4;
  p.hands_per_person = hands;
  p.people = people;
  p.person_min_depth_m = min_m;
  p.person_max_depth_m = max_m;
  p.skin_tone = 0.3;
  return p;
}

struct Match {
  int gt = 0, pred = 0, found = 0;
  double iou_sum = 0;
  double MeanIou() const { return found ? iou_sum / found : 0; }
};

// Greedy IoU matching against the wrist-cut ground truth of a synthetic frame.
void Score(const SynthFrame& f, const SegmentationResult& r, Match& m) {
  std::vector<char> used(r.hands.size(), 0);
  for (const HandGroundTruth& g : f.ground_truth.hands) {
    const cv::Mat gt = f.hand_mask == g.id;
    const int area = cv::countNonZero(gt);
    if (area < 20) continue;
    ++m.gt;
    double best = 0;
    size_t best_i = 0;
    for (size_t i = 0; i < r.hands.size(); ++i) {
      const HandObservation& h = r.hands[i];
      const int inter = cv::countNonZero(gt(h.bbox_px) & h.mask);
      const double iou = double(inter) / (area + h.area_px - inter);
      if (!used[i] && iou > best) {
        best = iou;
        best_i = i;
      }
    }
    if (best >= 0.5) {
      used[best_i] = 1;
      ++m.found;
      m.iou_sum += best;
    }
  }
  m.pred += int(r.hands.size());
}

class SegmentationEveryMethod : public ::testing::TestWithParam<SegmentMethod> {};

TEST_P(SegmentationEveryMethod, FindsTheHandOfOnePerson) {
  const SynthSequence seq(Scene(1, 1), FastKinect(), 11);
  SegmentationParams p;
  p.method = GetParam();
  const HandSegmenter seg(p);
  Match m;
  for (int i = 0; i < 3; ++i) {
    const SynthFrame f = seq.Render(i);
    const SegmentationResult r = seg.Segment(f.frame);
    ASSERT_FALSE(r.people.empty());
    Score(f, r, m);
    for (const HandObservation& h : r.hands) {
      EXPECT_EQ(h.person_id, r.people[0].id);
      EXPECT_TRUE(h.metric);
      EXPECT_GT(h.palm_radius_m, 0.015);
      EXPECT_LT(h.palm_radius_m, 0.07);
      EXPECT_FALSE(h.contour.empty());
    }
  }
  EXPECT_EQ(m.gt, 3);
  // grow follows the arm into the body now and then (docs/segmentation.md): one miss allowed.
  EXPECT_GE(m.found, GetParam() == SegmentMethod::kGrow ? 2 : 3) << ToString(GetParam());
  EXPECT_LE(m.pred, 3);
  EXPECT_GE(m.MeanIou(), 0.7);
}

INSTANTIATE_TEST_SUITE_P(AllMethods, SegmentationEveryMethod,
                         ::testing::Values(SegmentMethod::kBand, SegmentMethod::kRect, SegmentMethod::kSphere,
                                           SegmentMethod::kGrow, SegmentMethod::kSphereGrow),
                         [](const ::testing::TestParamInfo<SegmentMethod>& method) {
                           std::string n = ToString(method.param);
                           for (auto& ch : n) ch = ch == '-' ? '_' : ch;
                           return n;
                         });

TEST(SegmentationScenes, TwoHandsOfOnePerson) {
  const SynthSequence seq(Scene(2, 1), FastKinect(), 5);
  // Hands close before the chest at 1.2..1.8 m: sphere-grow keeps the chest out of the region
  // (the default sphere finds 3 of these 6; docs/segmentation.md).
  SegmentationParams p;
  p.method = SegmentMethod::kSphereGrow;
  const HandSegmenter seg(p);
  Match m;
  for (int i = 0; i < 3; ++i) {
    const SynthFrame f = seq.Render(i);
    const SegmentationResult r = seg.Segment(f.frame);
    Score(f, r, m);
    if (r.hands.size() == 2) {
      EXPECT_EQ(r.hands[0].person_id, r.hands[1].person_id);
    }
  }
  EXPECT_EQ(m.gt, 6);
  EXPECT_GE(m.found, 5);
  EXPECT_LE(m.pred, 6);
}

// Issue 5 regression: the second hand raised beside the head with its forearm leaning towards the
// camera (`synth --frames 200 --seed 3 --hands 2 --people 1`, frames 65..79). The forearm is the
// nearest point of what is left after the first hand; before the second candidate moved to its
// arm's end like the first, the forearm was reported and the raised hand missed in all 15 frames.
// `synth --frames 200 --seed 3 --hands 2 --people 1` (the "2 hands, 1 person" set of docs/segmentation.md).
SynthSequence TwoHandsOnePersonSeed3() {
  SynthParams p;
  p.frames = 200;
  p.hands_per_person = 2;
  p.people = 1;
  return SynthSequence(p, FastKinect(), 3);
}

TEST(SegmentationScenes, Regression_5_SecondHandAtTheEndOfAForearmLeaningForward) {
  const SynthSequence seq = TwoHandsOnePersonSeed3();
  const HandSegmenter seg;
  int found = 0;
  for (int i = 65; i < 80; i += 2) {
    const SynthFrame f = seq.Render(i);
    const SegmentationResult r = seg.Segment(f.frame);
    Match m;
    Score(f, r, m);
    EXPECT_EQ(m.gt, 2) << "frame " << i;
    EXPECT_EQ(m.found, 2) << "frame " << i;
    EXPECT_EQ(m.pred, 2) << "frame " << i;
    found += m.found;
  }
  EXPECT_EQ(found, 16);
}

// The hand of `frame` showing `gesture` (nullptr when none does).
const HandGroundTruth* HandShowing(const SynthFrame& frame, Gesture gesture) {
  for (const HandGroundTruth& g : frame.ground_truth.hands)
    if (g.gesture == gesture) return &g;
  return nullptr;
}

// The found hand whose silhouette has the largest IoU with the ground-truth hand `id`, and that IoU
// ({nullptr, 0} when none overlaps it).
std::pair<const HandObservation*, double> BestSilhouette(const SynthFrame& frame, int id, const SegmentationResult& r) {
  const cv::Mat gt = frame.hand_mask == id;
  const int area = cv::countNonZero(gt);
  std::pair<const HandObservation*, double> best{nullptr, 0.0};
  for (const HandObservation& h : r.hands) {
    const int inter = cv::countNonZero(gt(h.bbox_px) & h.Silhouette());
    const double v = double(inter) / (area + cv::countNonZero(h.Silhouette()) - inter);
    if (v > best.second) best = {&h, v};
  }
  return best;
}

// Issue 5: the sphere holds the palm (SphereParams::hold_palm). The same recording's second hand
// (`synth --seed 3 --hands 2 --people 1`), raised open beside the head in frames 0..44, has its
// nearest point at the fingertips; the 0.14 m sphere around them ended in the palm, and the palm
// centre of what was left sat 3 to 5 px towards the fingers (`eval segment`: median palm error 37 mm
// over those 45 frames).
// Moved towards the palm by the shortfall, the sphere holds the palm out to the wrist cut.
TEST(SegmentationScenes, SphereHoldsThePalmOfAHandHeldUpWithItsFingertipsNearest) {
  const SynthSequence seq = TwoHandsOnePersonSeed3();
  SegmentationParams off;
  off.sphere.hold_palm = false;
  const HandSegmenter held, kept(off);
  double iou[2] = {0, 0}, palm[2] = {0, 0};
  int n = 0;
  for (int i = 2; i < 44; i += 6) {
    const SynthFrame f = seq.Render(i);
    const HandGroundTruth* open = HandShowing(f, Gesture::kOpen);
    ASSERT_NE(open, nullptr) << "frame " << i;
    const HandSegmenter* segs[2] = {&kept, &held};
    for (int k = 0; k < 2; ++k) {
      const SegmentationResult r = segs[k]->Segment(f.frame);
      EXPECT_EQ(r.hands.size(), 2u) << "frame " << i;
      const auto [match, best] = BestSilhouette(f, open->id, r);
      ASSERT_NE(match, nullptr) << "frame " << i;
      iou[k] += best;
      palm[k] += cv::norm(cv::Vec3d(match->palm_center_m.x, match->palm_center_m.y, match->palm_center_m.z) -
                          open->palm_center_m);
    }
    ++n;
  }
  ASSERT_EQ(n, 7);
  for (double& v : iou) v /= n;
  for (double& v : palm) v /= n;
  // Measured (silhouette IoU, 3D palm-centre error, mean of the 7 frames): 0.653 -> 0.812, 29.6 -> 23.8 mm
  // with the mask's own palm centre; 26.7 -> 23.1 mm with the palm mask's (the default since session 25).
  EXPECT_GT(iou[1], iou[0] + 0.10) << iou[0] << " -> " << iou[1];
  EXPECT_GT(iou[1], 0.78);
  EXPECT_LT(palm[1], palm[0] - 0.003) << palm[0] << " -> " << palm[1];
}

// A "four" hand whose folded thumb, across the palm, is its nearest point: the candidate moves away
// from the arm, towards the fingers, and the sphere cut from there ended a few rows short of the
// wrist. The palm's reach was measured from the candidate before the move, so the sphere was never
// moved back towards the palm. Measured from the sphere's own centre it is (session 22).
TEST(SegmentationScenes, SphereHoldsThePalmFromWhereItWasCutAfterTheMoveAwayFromTheArm) {
  const SynthSequence seq = TwoHandsOnePersonSeed3();
  const HandSegmenter seg;
  double iou = 0;
  int n = 0;
  for (int i : {67, 135, 150, 152}) {
    const SynthFrame f = seq.Render(i);
    const HandGroundTruth* four = HandShowing(f, Gesture::kFour);
    ASSERT_NE(four, nullptr) << "frame " << i;
    iou += BestSilhouette(f, four->id, seg.Segment(f.frame)).second;
    ++n;
  }
  iou /= n;
  // Measured (silhouette IoU, mean of the 4 frames): 0.837 with the reach from the candidate, 0.869.
  EXPECT_GT(iou, 0.86);
}

// The palm centre from the palm mask (SegmentationParams::palm_holes_connectivity): the region
// with its edge holes joined through 4 neighbours, without the ring of background holes that 8 take
// in. Every tenth frame of the two-hand recording (2.5 to 3 m, palm radii under 8 px): the masks,
// contours and inscribed circles are the same as with one mask for both (8), only the reported
// centre moves, and it moves nearer the true palm centre. Above palm_holes_max_radius_px (here set
// to 1 px) the hand keeps its mask's centre.
TEST(SegmentationScenes, PalmCentreFromThePalmMaskIsNearerTheTruthAndTheMasksStay) {
  const SynthSequence seq = TwoHandsOnePersonSeed3();
  SegmentationParams one_mask, gated;
  one_mask.palm_holes_connectivity = 8;
  gated.palm_holes_max_radius_px = 1;
  const HandSegmenter palm_mask, single(one_mask), near_only(gated);
  ASSERT_EQ(SegmentationParams{}.palm_holes_connectivity, 4);
  std::vector<double> err[2];
  for (int i = 0; i < 200; i += 10) {
    const SynthFrame f = seq.Render(i);
    const SegmentationResult a = single.Segment(f.frame), b = palm_mask.Segment(f.frame), c = near_only.Segment(f.frame);
    ASSERT_EQ(a.hands.size(), b.hands.size()) << "frame " << i;
    ASSERT_EQ(a.hands.size(), c.hands.size()) << "frame " << i;
    for (size_t k = 0; k < a.hands.size(); ++k) {
      const HandObservation &x = a.hands[k], &y = b.hands[k];
      EXPECT_EQ(c.hands[k].palm_center_m, x.palm_center_m) << "frame " << i;
      EXPECT_EQ(x.bbox_px, y.bbox_px) << "frame " << i;
      EXPECT_EQ(x.contour, y.contour) << "frame " << i;
      EXPECT_EQ(x.palm_center_dt_px, y.palm_center_dt_px) << "frame " << i;
      EXPECT_EQ(x.palm_radius_px, y.palm_radius_px) << "frame " << i;
      EXPECT_EQ(cv::countNonZero(x.silhouette != y.silhouette), 0) << "frame " << i;
    }
    for (const HandGroundTruth& h : f.ground_truth.hands) {
      const cv::Point3d truth(h.palm_center_m[0], h.palm_center_m[1], h.palm_center_m[2]);
      const SegmentationResult* rs[2] = {&a, &b};
      for (int k = 0; k < 2; ++k) {
        double best = 1e9;
        for (const HandObservation& o : rs[k]->hands) best = std::min(best, cv::norm(o.palm_center_m - truth));
        if (best < 0.06) err[k].push_back(best);
      }
    }
  }
  ASSERT_EQ(err[0].size(), err[1].size());
  ASSERT_GE(err[0].size(), 36u);
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  const auto mean = [](const std::vector<double>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / v.size(); };
  // Measured: mean 15.3 -> 14.1 mm over the 40 hands. (The medians were 17.2 -> 13.7 mm before the
  // wrist's depth cues; with them, 10.0 and 11.5 mm: a few hands either side of the middle.)
  EXPECT_LT(mean(err[1]), mean(err[0]) - 0.0008) << mean(err[0]) << " -> " << mean(err[1]);
  EXPECT_LT(median(err[1]), 0.015);
}

TEST(SegmentationScenes, TwoPeopleOneHandEach) {
  const SynthSequence seq(Scene(1, 2, 1.5, 2.2), FastKinect(), 21);
  const HandSegmenter seg;
  Match m;
  for (int i = 0; i < 3; ++i) {
    const SynthFrame f = seq.Render(i);
    const SegmentationResult r = seg.Segment(f.frame);
    EXPECT_GE(r.people.size(), 2u);
    Score(f, r, m);
    if (r.hands.size() == 2) {
      EXPECT_NE(r.hands[0].person_id, r.hands[1].person_id);
    }
  }
  EXPECT_EQ(m.gt, 6);
  EXPECT_GE(m.found, 5);
  EXPECT_LE(m.pred, 6);
}

TEST(SegmentationScenes, EmptyRoomAndInvalidDepthGiveEmptyResults) {
  const RgbdCalibration calib = FastKinect();
  RgbdFrame f;
  f.calibration = calib;
  f.depth_unit_m = 0.001;
  f.depth = cv::Mat(calib.depth.size(), CV_16UC1, cv::Scalar(0));
  const HandSegmenter seg;
  SegmentationResult r = seg.Segment(f);
  EXPECT_TRUE(r.hands.empty());
  EXPECT_TRUE(r.people.empty());
  // A bare wall at 2.5 m: a layer, but flat and too wide for a person; no hand.
  f.depth.setTo(2500);
  r = seg.Segment(f);
  EXPECT_TRUE(r.hands.empty());
  EXPECT_TRUE(r.people.empty());
}

// The silhouette rims of a designed hand (square interior at rows/cols 6..13): the hand's own rim
// (rows/cols 5 and 14) and the background's rim around it (4 and 15) are depth holes, as a ToF
// camera loses both sides of an edge. One pixel of the hand's rim kept its depth and is in the
// region. Through 4 neighbours only holes that touch the region across an edge join it; through 8
// the rim's corners and the kept pixel's diagonal neighbours in the background's rim join too.
TEST(SegmentationEdgeHoles, FourNeighboursTakeTheHandsRimNotTheBackgroundsCorners) {
  cv::Mat depth(20, 20, CV_16UC1, cv::Scalar(1500));
  depth(cv::Rect(4, 4, 12, 12)).setTo(0);
  depth(cv::Rect(6, 6, 8, 8)).setTo(1000);
  depth.at<uint16_t>(5, 9) = 1000;  // the rim pixel that kept its depth
  const cv::Mat before = depth == 1000;
  cv::Mat four = before.clone();
  internal::AddDepthHoles(four, depth, 1, 4);
  cv::Mat expected = before.clone();
  expected(cv::Rect(6, 5, 8, 1)).setTo(255);   // the hand's rim: top row ...
  expected(cv::Rect(6, 14, 8, 1)).setTo(255);  // ... bottom row
  expected(cv::Rect(5, 6, 1, 8)).setTo(255);   // ... left and right columns, corners excepted
  expected(cv::Rect(14, 6, 1, 8)).setTo(255);
  expected.at<uint8_t>(4, 9) = 255;            // the one background-rim hole beside the kept pixel
  EXPECT_EQ(cv::countNonZero(four != expected), 0);
  cv::Mat eight = before.clone();
  internal::AddDepthHoles(eight, depth, 1, 8);
  for (const cv::Point p : {cv::Point(5, 5), cv::Point(14, 5), cv::Point(5, 14), cv::Point(14, 14), cv::Point(8, 4),
                            cv::Point(10, 4)}) {
    expected.at<uint8_t>(p) = 255;
  }
  EXPECT_EQ(cv::countNonZero(eight != expected), 0);

  // Radius 2: the city-block ball (13 pixels) or the 5x5 square around a lone pixel among holes.
  cv::Mat field(9, 9, CV_16UC1, cv::Scalar(0));
  field.at<uint16_t>(4, 4) = 800;
  cv::Mat lone = field == 800;
  internal::AddDepthHoles(lone, field, 2, 4);
  EXPECT_EQ(cv::countNonZero(lone), 13);
  EXPECT_EQ(lone.at<uint8_t>(2, 4), 255);
  EXPECT_EQ(lone.at<uint8_t>(3, 3), 255);
  EXPECT_EQ(lone.at<uint8_t>(2, 3), 0);
  lone = field == 800;
  internal::AddDepthHoles(lone, field, 2, 8);
  EXPECT_EQ(cv::countNonZero(lone), 25);
  // 0 adds nothing; bad types, sizes and connectivities are errors.
  cv::Mat same = before.clone();
  internal::AddDepthHoles(same, depth, 0, 4);
  EXPECT_EQ(cv::countNonZero(same != before), 0);
  cv::Mat wrong_type;
  depth.convertTo(wrong_type, CV_32F);
  EXPECT_THROW(internal::AddDepthHoles(same, wrong_type, 1, 4), InvalidArgument);
  EXPECT_THROW(internal::AddDepthHoles(same, depth(cv::Rect(0, 0, 10, 10)), 1, 4), InvalidArgument);
  EXPECT_THROW(internal::AddDepthHoles(same, depth, 1, 6), InvalidArgument);
  SegmentationParams p;
  p.edge_holes_connectivity = 6;
  ASSERT_EQ(p.Validate().size(), 1u);
  EXPECT_NE(p.Validate()[0].find("edge_holes_connectivity"), std::string::npos);
  SegmentationParams q;
  q.palm_holes_connectivity = 2;
  q.palm_holes_max_radius_px = 0;
  const std::vector<std::string> problems = q.Validate();
  ASSERT_EQ(problems.size(), 2u);
  EXPECT_NE(problems[0].find("palm_holes_connectivity must be 4 or 8 (got 2)"), std::string::npos) << problems[0];
  EXPECT_NE(problems[1].find("palm_holes_max_radius_px"), std::string::npos) << problems[1];
  EXPECT_THROW(HandSegmenter{q}, InvalidArgument);
}

// The tight rule on a designed edge: a 20x20 hand at 1000 mm before a wall at 2000 mm, with a ring
// of holes (the wall's rim) round it. Along each side of the hand's own rim, from one corner, a
// hole, a kept reading and a flying reading (1500 mm) follow one another; one rim pixel reads
// 500 mm instead (something in front). Holes and flying pixels of the hand's rim join (two or three
// kept neighbours each); no pixel of the wall's rim does (at most one kept rim pixel beside it); the
// pixel in front does not. The 8-neighbour rule takes in much of the ring and none of the flying.
TEST(SegmentationEdgeHoles, TightRuleTakesTheHandsRimAndLeavesTheBackgroundsRim) {
  cv::Mat depth(40, 40, CV_16UC1, cv::Scalar(2000));
  depth(cv::Rect(9, 9, 22, 22)).setTo(0);  // the wall's rim
  depth(cv::Rect(10, 10, 20, 20)).setTo(1000);
  const cv::Mat truth = depth == 1000;
  const uint16_t kPattern[3] = {0, 1000, 1500};  // by the position along the side, corners first
  for (int i = 0; i < 20; ++i) {
    const uint16_t v = (i == 0 || i == 19) ? 0 : kPattern[i % 3];
    depth.at<uint16_t>(10, 10 + i) = v;  // top, from the left
    depth.at<uint16_t>(10 + i, 29) = v;  // right, from the top
    depth.at<uint16_t>(29, 29 - i) = v;  // bottom, from the right
    depth.at<uint16_t>(29 - i, 10) = v;  // left, from the bottom
  }
  depth.at<uint16_t>(10, 16) = 500;  // was a hole
  cv::Mat expected = truth.clone();
  expected.at<uint8_t>(10, 16) = 0;
  const cv::Mat region = depth == 1000;  // what a depth band around the hand keeps
  cv::Mat tight = region.clone();
  internal::AddTightEdges(tight, depth, 1);
  EXPECT_EQ(cv::countNonZero(tight != expected), 0);
  cv::Mat eight = region.clone();
  internal::AddDepthHoles(eight, depth, 1, 8);
  EXPECT_GT(cv::countNonZero(eight & ~truth), 40);              // the wall's rim
  EXPECT_EQ(cv::countNonZero(truth & ~eight & (depth == 1500)), 4 * 6);  // the flying rim pixels
  // 0 adds nothing; bad types and sizes are errors.
  cv::Mat same = region.clone();
  internal::AddTightEdges(same, depth, 0);
  EXPECT_EQ(cv::countNonZero(same != region), 0);
  cv::Mat wrong_type;
  depth.convertTo(wrong_type, CV_32F);
  EXPECT_THROW(internal::AddTightEdges(same, wrong_type, 1), InvalidArgument);
  EXPECT_THROW(internal::AddTightEdges(same, depth(cv::Rect(0, 0, 10, 10)), 1), InvalidArgument);
}

// The silhouette's rim rule on a designed straight edge: a 21x21 hand at 1000 mm before a wall at
// 2000 mm. The hand's own rim keeps every second reading (corners included) and loses the others
// (holes, and flying readings at 1500 mm, in turn); the wall's rim round it is holes with a flying
// reading every fifth pixel; one rim pixel reads 500 mm (something in front). Every lost pixel of the
// hand's rim shares an edge with the interior and joins; a pixel of the wall's rim shares an edge
// with one rim pixel at most, and where that one was lost its two kept corner neighbours are not
// enough: nothing of the wall's rim joins, so the result is the hand exactly (less the pixel in
// front). The "two of eight" rule of AddTightEdges takes in the wall's rim beside every lost pixel.
TEST(SegmentationEdgeHoles, RimRuleTakesTheHandsRimAndNoneOfTheWallsBesideTwoKeptCorners) {
  cv::Mat depth(41, 41, CV_16UC1, cv::Scalar(2000));
  depth(cv::Rect(9, 9, 23, 23)).setTo(0);  // the wall's rim
  for (int i = 0; i < 23; i += 5) {
    depth.at<uint16_t>(9, 9 + i) = depth.at<uint16_t>(31, 9 + i) = 1500;
    depth.at<uint16_t>(9 + i, 9) = depth.at<uint16_t>(9 + i, 31) = 1500;
  }
  depth(cv::Rect(10, 10, 21, 21)).setTo(1000);
  const cv::Mat truth = depth == 1000;
  for (int i = 1; i < 20; i += 2) {  // odd positions along each side are lost; the corners are kept
    const uint16_t v = i % 4 == 1 ? 0 : 1500;
    depth.at<uint16_t>(10, 10 + i) = depth.at<uint16_t>(30, 10 + i) = v;
    depth.at<uint16_t>(10 + i, 10) = depth.at<uint16_t>(10 + i, 30) = v;
  }
  depth.at<uint16_t>(10, 13) = 500;  // was flying
  cv::Mat expected = truth.clone();
  expected.at<uint8_t>(10, 13) = 0;
  const cv::Mat region = depth == 1000;  // what a depth band around the hand keeps
  cv::Mat ruled = region.clone();
  internal::AddRimPixels(ruled, depth);
  EXPECT_EQ(cv::countNonZero(ruled != expected), 0);
  cv::Mat two_of_eight = region.clone();
  internal::AddTightEdges(two_of_eight, depth, 1);
  EXPECT_GE(cv::countNonZero(two_of_eight & ~truth), 4 * 9);  // beside each lost pixel but the corners'
  EXPECT_EQ(cv::countNonZero(truth & ~two_of_eight), 1);
  // A border pixel counts what lies inside the image only; bad types and sizes are errors.
  cv::Mat corner(3, 3, CV_8UC1, cv::Scalar(0));
  corner.at<uint8_t>(0, 1) = corner.at<uint8_t>(1, 0) = 255;
  internal::AddRimPixels(corner, cv::Mat(3, 3, CV_16UC1, cv::Scalar(0)));
  EXPECT_EQ(corner.at<uint8_t>(0, 0), 255);  // two edge neighbours
  EXPECT_EQ(corner.at<uint8_t>(1, 1), 255);  // two edge neighbours
  EXPECT_EQ(corner.at<uint8_t>(2, 2), 0);    // none
  cv::Mat wrong_type;
  depth.convertTo(wrong_type, CV_32F);
  cv::Mat same = region.clone();
  EXPECT_THROW(internal::AddRimPixels(same, wrong_type), InvalidArgument);
  EXPECT_THROW(internal::AddRimPixels(same, depth(cv::Rect(0, 0, 10, 10))), InvalidArgument);
}

// On rendered frames (Kinect v2 noise: 60 % of the pixels on both sides of every edge are holes)
// the mask through 4 neighbours is about as large as the true hand; through 8 (the default) it is
// a rim wider: the pixels outside the truth are 4.0 % of the true area on these frames, against
// 8.2 %.
TEST(SegmentationEdgeHoles, FourNeighboursGiveAMaskNoRimWiderThanTheHand) {
  const SynthSequence seq(Scene(1, 1), FastKinect(), 11);
  const auto Outside = [&](int connectivity, Match& m, bool tight = false) {
    SegmentationParams p;
    p.edge_holes_connectivity = connectivity;
    p.tight_edges = tight;
    const HandSegmenter seg(p);
    long truth = 0, outside = 0;
    for (int i = 0; i < 4; ++i) {
      const SynthFrame f = seq.Render(i);
      const SegmentationResult r = seg.Segment(f.frame);
      Score(f, r, m);
      truth += cv::countNonZero(f.hand_mask > 0);
      for (const HandObservation& h : r.hands) outside += cv::countNonZero(h.mask & (f.hand_mask(h.bbox_px) == 0));
    }
    return double(outside) / double(truth);
  };
  Match m4, m8;
  const double four = Outside(4, m4), eight = Outside(8, m8);
  ASSERT_EQ(m4.found, 4);
  ASSERT_EQ(m8.found, 4);
  EXPECT_LT(four, 0.06);
  EXPECT_GT(eight, 0.07);
  EXPECT_GT(m4.MeanIou(), m8.MeanIou() + 0.005);
  // The tight rule keeps most of the background's rim out too (5.4 % outside on these frames) and
  // takes the hand's flying rim pixels in; at 1.2-1.8 m its IoU is between the two (its gain is on
  // far hands, docs/segmentation.md).
  Match mt;
  const double tight = Outside(8, mt, true);
  ASSERT_EQ(mt.found, 4);
  EXPECT_LT(tight, eight - 0.02);
  EXPECT_GT(mt.MeanIou(), m8.MeanIou() + 0.004);
}

// The default silhouette: the rim rule's pixels, while the mask, contour and palm centre (what the
// fingers and pointing use) stay those of the every-hole rule. On rendered frames it lies closer to
// the truth than the mask (fewer pixels outside, higher IoU), and switching it off changes nothing
// else.
TEST(SegmentationEdgeHoles, SilhouetteIsTighterThanTheMaskAndLeavesTheAnalysisAlone) {
  const SynthSequence seq(Scene(1, 1, 2.4, 2.9), FastKinect(), 11);
  SegmentationParams off;
  off.tight_silhouette = false;
  const HandSegmenter with(SegmentationParams{}), without(off);
  Match by_mask, by_silhouette;
  long outside_mask = 0, outside_silhouette = 0;
  for (int i = 0; i < 4; ++i) {
    const SynthFrame f = seq.Render(i);
    const SegmentationResult r = with.Segment(f.frame), r_off = without.Segment(f.frame);
    ASSERT_EQ(r.hands.size(), r_off.hands.size());
    SegmentationResult as_silhouette = r;
    for (size_t k = 0; k < r.hands.size(); ++k) {
      const HandObservation &h = r.hands[k], &o = r_off.hands[k];
      EXPECT_TRUE(o.silhouette.empty());
      ASSERT_EQ(h.silhouette.size(), h.mask.size());
      EXPECT_EQ(cv::countNonZero(h.mask != o.mask), 0);
      EXPECT_EQ(h.contour, o.contour);
      EXPECT_EQ(h.palm_center_px, o.palm_center_px);
      const cv::Mat outside = f.hand_mask(h.bbox_px) == 0;
      outside_mask += cv::countNonZero(h.mask & outside);
      outside_silhouette += cv::countNonZero(h.silhouette & outside);
      as_silhouette.hands[k].mask = h.silhouette;
      as_silhouette.hands[k].area_px = cv::countNonZero(h.silhouette);
    }
    Score(f, r, by_mask);
    Score(f, as_silhouette, by_silhouette);
    const cv::Mat painted = PaintHandSilhouettes(r.hands, f.frame.depth.size());
    for (const HandObservation& h : r.hands) {
      EXPECT_EQ(cv::countNonZero((painted(h.bbox_px) == h.id) != h.silhouette), 0);
    }
  }
  ASSERT_GE(by_mask.found, 4);
  EXPECT_LT(outside_silhouette * 3, outside_mask * 2);  // 123 against 239 pixels
  EXPECT_GT(by_silhouette.MeanIou(), by_mask.MeanIou() + 0.04);  // 0.824 against 0.765
}

// The colour rule at the rim (internal::ColorRim) on a designed scene: a 41x41 depth camera and a
// colour camera at the same place with twice its resolution, so that each depth pixel's ray meets
// the colour image in the middle of its own 2x2 colour pixels. A square hand at 1.0 m in front of
// a wall at 2.0 m; the sensor lost the hand's outer ring and the wall's ring around it (every pixel
// of both), so the depth says nothing about where the hand ends. The silhouette given is the
// region with every hole within a pixel (a pixel too wide all round).
struct RimScene {
  RgbdCalibration calibration;
  cv::Mat depth, truth, kept, silhouette, color;
  cv::Rect bbox;
};

RimScene MakeRimScene(int color_scale = 2) {
  RimScene s;
  CameraIntrinsics d;
  d.fx = d.fy = 40;
  d.cx = d.cy = 20;
  d.width = d.height = 41;
  s.calibration.depth = d;
  s.calibration.color = ScaleIntrinsics(d, {41 * color_scale, 41 * color_scale});
  s.calibration.depth_unit_m = 0.001;
  s.depth = cv::Mat(41, 41, CV_16UC1, cv::Scalar(2000));
  s.truth = cv::Mat(41, 41, CV_8UC1, cv::Scalar(0));
  s.truth(cv::Rect(12, 10, 15, 19)).setTo(255);
  s.depth.setTo(1000, s.truth);
  cv::Mat ring;
  cv::dilate(s.truth, ring, cv::Mat(3, 3, CV_8UC1, cv::Scalar(1)));
  cv::Mat inner;
  cv::erode(s.truth, inner, cv::Mat(3, 3, CV_8UC1, cv::Scalar(1)));
  ring &= ~inner;  // the hand's outer ring and the wall's ring around it
  s.depth.setTo(0, ring);
  s.kept = s.depth == 1000;
  cv::dilate(s.kept, s.silhouette, cv::Mat(5, 5, CV_8UC1, cv::Scalar(1)));  // every hole within two pixels
  s.bbox = cv::boundingRect(s.silhouette);
  s.silhouette = s.silhouette(s.bbox).clone();
  // Colour: skin on the hand, blue on the wall, painted per depth pixel.
  cv::Mat labels(41, 41, CV_8UC3, cv::Scalar(200, 60, 30));
  labels.setTo(cv::Scalar(90, 140, 210), s.truth);
  cv::resize(labels, s.color, s.calibration.color.size(), 0, 0, cv::INTER_NEAREST);
  return s;
}

TEST(SegmentationColorRim, LostRimGoesToTheSideItsColourIs) {
  RimScene s = MakeRimScene();
  const ColorRimParams p;
  cv::Mat sil = s.silhouette.clone();
  EXPECT_GT(cv::countNonZero(sil != s.truth(s.bbox)), 60);  // two rings too many
  internal::ColorRim(sil, s.bbox, s.kept, cv::Rect(0, 0, 41, 41), s.depth, 0.001, s.calibration, s.color, {}, p);
  // Only pixels within one pixel of the given silhouette are decided: the outer of its two extra
  // rings goes, the inner one too, and the hand's lost ring stays.
  EXPECT_EQ(cv::countNonZero(sil != s.truth(s.bbox)), 0);
  // The same with the colour camera 4 cm to the side (its extrinsics): the rays are looked up at the
  // hand's depth, where the hand is, not at the wall's.
  RimScene moved = MakeRimScene();
  moved.calibration.depth_to_color.translation_m = {-0.04, 0, 0};
  // At the hand's depth (1 m) the colour camera sees everything 0.04 fx further left.
  const cv::Mat shifted = (cv::Mat_<double>(2, 3) << 1, 0, -0.04 * moved.calibration.color.fx, 0, 1, 0);
  cv::warpAffine(moved.color, moved.color, shifted, moved.color.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
  cv::Mat sil2 = moved.silhouette.clone();
  internal::ColorRim(sil2, moved.bbox, moved.kept, cv::Rect(0, 0, 41, 41), moved.depth, 0.001, moved.calibration,
                     moved.color, {}, p);
  EXPECT_EQ(cv::countNonZero(sil2 != moved.truth(moved.bbox)), 0);
}

TEST(SegmentationColorRim, LeavesTheRimAloneWhereColourCannotTell) {
  const ColorRimParams p;
  const cv::Rect all(0, 0, 41, 41);
  {  // hand and wall of one colour
    RimScene s = MakeRimScene();
    s.color.setTo(cv::Scalar(90, 140, 210));
    cv::Mat sil = s.silhouette.clone();
    internal::ColorRim(sil, s.bbox, s.kept, all, s.depth, 0.001, s.calibration, s.color, {}, p);
    EXPECT_EQ(cv::countNonZero(sil != s.silhouette), 0);
  }
  {  // colour coarser than the depth (half its resolution)
    RimScene s = MakeRimScene();
    s.calibration.color = ScaleIntrinsics(s.calibration.depth, {20, 20});
    cv::resize(s.color, s.color, {20, 20}, 0, 0, cv::INTER_AREA);
    cv::Mat sil = s.silhouette.clone();
    internal::ColorRim(sil, s.bbox, s.kept, all, s.depth, 0.001, s.calibration, s.color, {}, p);
    EXPECT_EQ(cv::countNonZero(sil != s.silhouette), 0);
    ColorRimParams any = p;  // the same colour decides when the resolution test is lifted
    any.min_color_px_per_depth_px = 0;
    internal::ColorRim(sil, s.bbox, s.kept, all, s.depth, 0.001, s.calibration, s.color, {}, any);
    EXPECT_GT(cv::countNonZero(sil != s.silhouette), 0);
  }
  {  // relative depth: no geometry to look the rays up with
    RimScene s = MakeRimScene();
    cv::Mat sil = s.silhouette.clone();
    internal::ColorRim(sil, s.bbox, s.kept, all, s.depth, 0, s.calibration, s.color, {}, p);
    EXPECT_EQ(cv::countNonZero(sil != s.silhouette), 0);
  }
  {  // beyond the wrist line (here the row 20, fingers up) and within the guard nothing changes
    RimScene s = MakeRimScene();
    cv::Mat sil = s.silhouette.clone();
    const internal::RimWrist wrist{true, {20, 20}, {0, -1}};
    internal::ColorRim(sil, s.bbox, s.kept, all, s.depth, 0.001, s.calibration, s.color, wrist, p);
    const int guard_row = 20 - int(p.wrist_guard_px) - s.bbox.y;  // rows below it are guarded
    const cv::Rect above(0, 0, sil.cols, guard_row + 1), below(0, guard_row + 1, sil.cols, sil.rows - guard_row - 1);
    EXPECT_EQ(cv::countNonZero(sil(above) != s.truth(s.bbox)(above)), 0);
    EXPECT_EQ(cv::countNonZero(sil(below) != s.silhouette(below)), 0);
  }
}

TEST(SegmentationColorRim, RejectsBadInput) {
  RimScene s = MakeRimScene();
  const cv::Rect all(0, 0, 41, 41);
  cv::Mat sil = s.silhouette.clone();
  cv::Mat gray;
  cv::cvtColor(s.color, gray, cv::COLOR_BGR2GRAY);
  EXPECT_THROW(internal::ColorRim(sil, s.bbox, s.kept, all, s.depth, 0.001, s.calibration, gray, {}, {}), InvalidArgument);
  EXPECT_THROW(internal::ColorRim(sil, s.bbox, s.kept, all, s.depth, 0.001, s.calibration, s.color(cv::Rect(0, 0, 40, 40)), {}, {}),
               InvalidArgument);
  EXPECT_THROW(internal::ColorRim(sil, s.bbox + cv::Point(30, 0), s.kept, all, s.depth, 0.001, s.calibration, s.color, {}, {}),
               InvalidArgument);
  EXPECT_THROW(internal::ColorRim(sil, cv::Rect(s.bbox.tl(), cv::Size(3, 3)), s.kept, all, s.depth, 0.001, s.calibration,
                                  s.color, {}, {}),
               InvalidArgument);
  ColorRimParams bad;
  bad.window_px = 0;
  bad.min_relative_margin = 2;
  EXPECT_THROW(internal::ColorRim(sil, s.bbox, s.kept, all, s.depth, 0.001, s.calibration, s.color, {}, bad), InvalidArgument);
  SegmentationParams q;
  q.color_rim = bad;
  const auto problems = q.Validate();
  ASSERT_EQ(problems.size(), 2u);
  EXPECT_NE(problems[0].find("color_rim.window_px"), std::string::npos) << problems[0];
  EXPECT_NE(problems[1].find("color_rim.min_relative_margin"), std::string::npos) << problems[1];
}

// On rendered frames with a Kinect v2's full colour (1920x1080, three colour pixels per depth
// pixel) the colour rule brings the silhouettes nearer the truth; the mask, contour and palm centre
// stay as they were.
TEST(SegmentationColorRim, FullColourSilhouettesAreNearerTheTruth) {
  const SynthSequence seq(Scene(1, 1, 2.4, 2.9), PresetCalibration(CameraPreset::kKinectV2), 11);
  SegmentationParams off;
  off.color_rim.enabled = false;
  const HandSegmenter with(SegmentationParams{}), without(off);
  Match by_colour, by_depth;
  for (int i = 0; i < 4; ++i) {
    const SynthFrame f = seq.Render(i);
    SegmentationResult r = with.Segment(f.frame), r_off = without.Segment(f.frame);
    ASSERT_EQ(r.hands.size(), r_off.hands.size());
    for (size_t k = 0; k < r.hands.size(); ++k) {
      HandObservation &h = r.hands[k], &o = r_off.hands[k];
      EXPECT_EQ(cv::countNonZero(h.mask != o.mask), 0);
      EXPECT_EQ(h.contour, o.contour);
      EXPECT_EQ(h.palm_center_px, o.palm_center_px);
      for (HandObservation* x : {&h, &o}) {
        x->mask = x->silhouette;
        x->area_px = cv::countNonZero(x->silhouette);
      }
    }
    Score(f, r, by_colour);
    Score(f, r_off, by_depth);
  }
  ASSERT_GE(by_depth.found, 4);
  EXPECT_EQ(by_colour.found, by_depth.found);
  // 0.840 against 0.824
  EXPECT_GT(by_colour.MeanIou(), by_depth.MeanIou() + 0.01) << by_colour.MeanIou() << " " << by_depth.MeanIou();
}

// A dataset's hand crop (depth and colour of one size, a generic calibration that only assumes
// them registered, no person-sized layer) keeps the rim rule's silhouette: the rule is for whole
// frames with a calibration (the ASL crops' colour lies several pixels off their depth).
TEST(SegmentationColorRim, HandCropsKeepTheDepthSilhouette) {
  const SynthSequence seq(Scene(1, 1), PresetCalibration(CameraPreset::kKinectV2), 11);
  const SynthFrame f = seq.Render(0);
  ASSERT_FALSE(f.ground_truth.hands.empty());
  const cv::Rect hand = cv::boundingRect(f.hand_mask == f.ground_truth.hands[0].id);
  const cv::Rect crop = cv::Rect(hand.x - 10, hand.y - 10, hand.width + 20, hand.height + 20) &
                        cv::Rect({0, 0}, f.frame.depth.size());
  RgbdFrame c;
  c.depth = f.frame.depth(crop).clone();
  c.color = ColorAtDepth(f.frame.depth, f.frame.color, f.frame.calibration)(crop).clone();  // registered
  c.depth_unit_m = 0.001;
  c.calibration = GenericCalibration(crop.size(), crop.size(), 0.001);
  for (CameraIntrinsics* k : {&c.calibration.depth, &c.calibration.color}) {  // the camera's focal length, as for ASL
    k->fx = k->fy = f.frame.calibration.depth.fx;
  }
  SegmentationParams off;
  off.color_rim.enabled = false;
  const SegmentationResult with = HandSegmenter(SegmentationParams{}).Segment(c), without = HandSegmenter(off).Segment(c);
  ASSERT_EQ(with.hands.size(), 1u);
  ASSERT_EQ(without.hands.size(), 1u);
  EXPECT_EQ(cv::countNonZero(with.hands[0].Silhouette() != without.hands[0].Silhouette()), 0);
}

// The wrist's depth cues (HandShapeParams::wrist_crease_m, wrist_step_m) on rendered frames at 1.5
// to 3 m: the silhouettes come nearer the truth.
TEST(SegmentationWrist, DepthCuesBringRenderedMasksNearerTheTruth) {
  SegmentationParams off;
  off.shape.wrist_crease_m = 0;
  off.shape.wrist_step_m = 0;
  const HandSegmenter with(SegmentationParams{}), without(off);
  Match cues, none;
  int changed = 0;
  // One frame of each of 24 sequences: each draws its own poses and gestures.
  for (uint64_t seed = 1; seed <= 24; ++seed) {
    SynthParams scene = Scene(2, 1, 1.5, 3.0);
    scene.frames = 1;
    const SynthSequence seq(scene, PresetCalibration(CameraPreset::kKinectV2), seed);
    const SynthFrame f = seq.Render(0);
    SegmentationResult r = with.Segment(f.frame), r_off = without.Segment(f.frame);
    ASSERT_EQ(r.hands.size(), r_off.hands.size());
    for (size_t k = 0; k < r.hands.size(); ++k) changed += r.hands[k].bbox_px != r_off.hands[k].bbox_px;
    for (SegmentationResult* q : {&r, &r_off}) {
      for (HandObservation& x : q->hands) {
        x.mask = x.silhouette;
        x.area_px = cv::countNonZero(x.silhouette);
      }
    }
    Score(f, r, cues);
    Score(f, r_off, none);
  }
  ASSERT_GE(none.found, 40);
  EXPECT_EQ(cues.found, none.found);
  EXPECT_GT(changed, 8);
  // 0.873 against 0.865
  EXPECT_GT(cues.MeanIou(), none.MeanIou() + 0.005) << cues.MeanIou() << " " << none.MeanIou();
}

// A dataset's hand crop (a stand-in person, not a person-sized layer) goes without them: a crop
// of a raised hand, its forearm stub 15 mm behind it from the palm's edge on, keeps the stub (a
// whole frame's hand loses it, as in HandShape.UnhintedHandCutWhereItsForearmStepsBack; here too
// when the rule is not held back).
TEST(SegmentationWrist, HandCropsGoWithoutTheDepthCues) {
  cv::Mat hand(160, 160, CV_8UC1, cv::Scalar(0));
  cv::circle(hand, {80, 70}, 22, cv::Scalar(255), cv::FILLED);
  for (int i = 0; i < 4; ++i) {
    const double a = (60 + 20.0 * i) * CV_PI / 180;
    cv::line(hand, cv::Point(80, 70) + cv::Point(int(18 * std::cos(a)), -int(18 * std::sin(a))),
             cv::Point(80, 70) + cv::Point(int(52 * std::cos(a)), -int(52 * std::sin(a))), cv::Scalar(255), 8);
  }
  cv::rectangle(hand, cv::Rect(67, 70, 26, 41), cv::Scalar(255), cv::FILLED);
  RgbdFrame c;
  c.depth = cv::Mat(160, 160, CV_16UC1, cv::Scalar(1500));  // a wall behind
  c.depth.setTo(800, hand);
  c.depth.rowRange(93, 160).setTo(815, hand.rowRange(93, 160));
  c.depth_unit_m = 0.001;
  c.calibration = GenericCalibration(c.depth.size(), c.depth.size(), 0.001);
  c.calibration.depth.fx = c.calibration.depth.fy = 600;  // the palm 3 cm across, all within the sphere
  SegmentationParams off;
  off.shape.wrist_crease_m = 0;
  off.shape.wrist_step_m = 0;
  const SegmentationResult with = HandSegmenter(SegmentationParams{}).Segment(c), without = HandSegmenter(off).Segment(c);
  ASSERT_EQ(with.hands.size(), 1u);
  ASSERT_EQ(without.hands.size(), 1u);
  ASSERT_EQ(with.hands[0].bbox_px, without.hands[0].bbox_px);
  EXPECT_EQ(cv::countNonZero(with.hands[0].mask != without.hands[0].mask), 0);
  EXPECT_GE(with.hands[0].bbox_px.br().y, 111) << "the stub is kept";
}

// A hand-made metric scene: body at 1.5 m, a grey (non-skin) box in front at 1.0 m, the hand at
// 1.2 m, and a skin-coloured disc behind the hand at 1.4 m.
struct SkinScene {
  RgbdFrame frame;
  cv::Mat skin;  // colour frame = depth frame (identity extrinsics, same intrinsics)
  cv::Point palm{200, 90};
  cv::Point box{100, 150};
};
SkinScene MakeSkinScene() {
  SkinScene s;
  const cv::Size size(320, 240);
  s.frame.calibration = GenericCalibration(size, size, 0.001);
  s.frame.depth_unit_m = 0.001;
  s.frame.depth = cv::Mat(size, CV_16UC1, cv::Scalar(0));
  s.skin = cv::Mat(size, CV_8UC1, cv::Scalar(0));
  cv::Mat& d = s.frame.depth;
  cv::rectangle(d, cv::Rect(60, 40, 200, 200), cv::Scalar(1500), cv::FILLED);           // body
  cv::circle(d, {240, 180}, 12, cv::Scalar(1400), cv::FILLED);                           // distractor
  cv::circle(s.skin, {240, 180}, 12, cv::Scalar(255), cv::FILLED);
  cv::rectangle(d, cv::Rect(s.box.x - 10, s.box.y - 10, 20, 20), cv::Scalar(1000), cv::FILLED);  // box
  cv::line(d, s.palm, s.palm + cv::Point(0, 60), cv::Scalar(1200), 12);                 // forearm
  cv::circle(d, s.palm, 10, cv::Scalar(1200), cv::FILLED);                               // palm
  for (int k = -2; k <= 2; ++k)                                                          // fingers
    cv::line(d, s.palm + cv::Point(4 * k, 0), s.palm + cv::Point(5 * k, -18), cv::Scalar(1200), 3);
  cv::Mat hand = d == 1200;
  s.skin.setTo(255, hand);
  return s;
}

// A 200-frame set as `rgbdhand synth --frames 200 --seed SEED --hands HANDS --people PEOPLE
// --color-size 480x270` makes it (frames are rendered one at a time, on demand).
SynthSequence SeededSet(int hands, int people, uint64_t seed) {
  SynthParams p;
  p.frames = 200;
  p.hands_per_person = hands;
  p.people = people;
  RgbdCalibration calibration = PresetCalibration(CameraPreset::kKinectV2);
  calibration.color = ScaleIntrinsics(calibration.color, {480, 270});
  return SynthSequence(p, calibration, seed);
}

// Frame i of a one-hand scene: the segmenter reports that hand and no other.
void ExpectTheOneHandAlone(const HandSegmenter& seg, const SynthFrame& f, int i) {
  ASSERT_EQ(f.ground_truth.hands.size(), 1u) << "frame " << i;
  const SegmentationResult r = seg.Segment(f.frame);
  EXPECT_EQ(r.hands.size(), 1u) << "frame " << i;
  Match m;
  Score(f, r, m);
  EXPECT_EQ(m.found, 1) << "frame " << i;
}

// A raised hand whose forearm hangs down in front of the body, the elbow low: the forearm's lower
// half lies more than 0.35 m from the hand's fingertips, and with the first hand's arm grown only
// that far the second search took the forearm and elbow for a second hand (`synth --seed 5 --hands
// 1 --people 1`, frames 46-66, 108-120, 162-174). Grown to the elbow, one hand is reported.
TEST(SegmentationCandidates, SecondHandIsNotTheFirstOnesForearm) {
  const SynthSequence seq = SeededSet(1, 1, 5);
  SegmentationParams short_arm;
  short_arm.candidates.arm_exclusion_m = 0.35;
  short_arm.candidates.second_shadow_m = 0;  // the arm's exclusion alone (the shadow rule catches these too)
  const HandSegmenter seg(SegmentationParams{}), before(short_arm);
  for (int i : {60, 115, 168}) {
    const SynthFrame f = seq.Render(i);
    ExpectTheOneHandAlone(seg, f, i);
    EXPECT_EQ(before.Segment(f.frame).hands.size(), 2u) << "frame " << i << ": the forearm as a second hand";
  }
}

// A raised hand whose upper arm and elbow lie beside and behind its forearm: the nearest point left
// after the first hand's arm is excluded is that forearm's noisy rim or the arm just behind it, and
// the region around it passed as a second hand (`synth --seed 7 --hands 1 --people 1`, frames 13,
// 16, 185, 187, 193). With the candidate passed over (CandidateParams::second_shadow_m), one hand.
TEST(SegmentationCandidates, SecondHandIsNotJustBehindTheFirstOnesForearm) {
  const SynthSequence seq = SeededSet(1, 1, 7);
  SegmentationParams off;
  off.candidates.second_shadow_m = 0;
  const HandSegmenter seg(SegmentationParams{}), before(off);
  int two_before = 0;
  for (int i : {13, 16, 187, 193}) {
    const SynthFrame f = seq.Render(i);
    ExpectTheOneHandAlone(seg, f, i);
    two_before += before.Segment(f.frame).hands.size() == 2u ? 1 : 0;
  }
  EXPECT_GE(two_before, 3) << "without the rule the arm is a second hand";
  const auto problems = CandidateParams{.second_shadow_m = -0.01}.Validate();
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("second_shadow_m"), std::string::npos) << problems[0];
}

TEST(SegmentationCandidates, NearestSkinPointSkipsNearerNonSkinAndFartherSkin) {
  const SkinScene s = MakeSkinScene();
  SegmentationParams p;
  p.find_people = false;  // the whole frame is one layer: the choice of candidate alone is tested
  const HandSegmenter seg(p);
  // Depth only: the nearest point is the box.
  SegmentationResult r = seg.Segment(s.frame);
  ASSERT_FALSE(r.candidates.empty());
  EXPECT_FALSE(r.candidates[0].from_skin);
  EXPECT_LE(cv::norm(r.candidates[0].px - s.box), 15.0);
  // With skin: the hand, not the box in front of it nor the skin disc behind it.
  r = seg.Segment(s.frame, s.skin);
  ASSERT_EQ(r.hands.size(), 1u);
  ASSERT_EQ(r.candidates.size(), 1u);
  EXPECT_TRUE(r.candidates[0].from_skin);
  EXPECT_NEAR(r.candidates[0].depth_units, 1200, 1);
  const cv::Point pc(int(std::lround(r.hands[0].palm_center_px.x)), int(std::lround(r.hands[0].palm_center_px.y)));
  EXPECT_EQ(s.frame.depth.at<uint16_t>(pc), 1200) << pc;  // on the hand
  EXPECT_NEAR(r.hands[0].mean_depth_m, 1.2, 0.01);
}

TEST(SegmentationCandidates, SkinMaskAtDepthFollowsTheCalibration) {
  const SkinScene s = MakeSkinScene();
  const cv::Mat at = SkinMaskAtDepth(s.frame.depth, 0.001, s.frame.calibration, s.skin);
  // Identity extrinsics and equal intrinsics: the mask maps onto itself where depth is valid.
  EXPECT_EQ(cv::countNonZero(at != (s.skin & (s.frame.depth > 0))), 0);
  // An ROI gives the same pixels.
  const cv::Rect roi(180, 60, 50, 50);
  EXPECT_EQ(cv::countNonZero(SkinMaskAtDepth(s.frame.depth, 0.001, s.frame.calibration, s.skin, roi) != at(roi)), 0);
}

TEST(SegmentationRelativeDepth, FindsTheHandWithoutMetricFields) {
  const SynthSequence seq(Scene(1, 1), FastKinect(), 11);
  const SynthFrame f = seq.Render(0);
  // Senz3D-like: min-max normalised to 1..254 (near = small), 0 = invalid.
  RgbdFrame rel = f.frame;
  // 0.5 .. 3.5 m mapped to 1..254; farther is lost (the Senz3D far speckle is invalid too).
  cv::Mat d;
  f.frame.depth.convertTo(d, CV_32F);
  d = (d - 500.0) * (253.0 / 3000.0) + 1.0;
  d.convertTo(rel.depth, CV_16U);
  rel.depth.setTo(0, (f.frame.depth == 0) | (f.frame.depth > 3500));
  rel.depth_unit_m = 0;
  const HandSegmenter seg;
  const SegmentationResult r = seg.Segment(rel);
  Match m;
  Score(f, r, m);
  EXPECT_EQ(m.found, 1);
  ASSERT_FALSE(r.hands.empty());
  EXPECT_FALSE(r.hands[0].metric);
  EXPECT_TRUE(std::isnan(r.hands[0].palm_center_m.x));
  EXPECT_TRUE(std::isnan(r.hands[0].area_m2));
}

TEST(SegmentationContract, RejectsBadInputAndParams) {
  const HandSegmenter seg;
  RgbdFrame f;
  f.calibration = FastKinect();
  f.depth = cv::Mat(f.calibration.depth.size(), CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(seg.Segment(f), InvalidArgument);
  f.depth = cv::Mat(100, 100, CV_16UC1, cv::Scalar(0));
  EXPECT_THROW(seg.Segment(f), InvalidArgument);  // size mismatch with the calibration
  f.depth = cv::Mat(f.calibration.depth.size(), CV_16UC1, cv::Scalar(0));
  EXPECT_THROW(seg.Segment(f, cv::Mat(10, 10, CV_8UC1)), InvalidArgument);  // skin not at colour size
  SegmentationParams p;
  p.sphere.radius_m = -1;
  p.candidates.max_hands_per_person = 3;
  EXPECT_EQ(p.Validate().size(), 2u);
  EXPECT_THROW(HandSegmenter{p}, InvalidArgument);
  try {
    HandSegmenter{p};
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("sphere.radius_m"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(SegmentationParams{}.Validate().empty());
  SegmentationParams q;
  q.sphere.hold_palm_min_m = -0.01;
  ASSERT_EQ(q.Validate().size(), 1u);
  EXPECT_NE(q.Validate()[0].find("sphere.hold_palm_min_m"), std::string::npos) << q.Validate()[0];
}

TEST(SegmentationNames, RoundTrip) {
  for (const std::string& n : SegmentMethodNames()) {
    const auto m = SegmentMethodFromString(n);
    ASSERT_TRUE(m) << n;
    EXPECT_EQ(ToString(*m), n);
  }
  EXPECT_EQ(SegmentMethodFromString("Sphere_Grow"), SegmentMethod::kSphereGrow);
  EXPECT_FALSE(SegmentMethodFromString("blob"));
}

TEST(SegmentationPeople, TwoPeopleAreTwoLayers) {
  const SynthSequence seq(Scene(1, 2, 1.5, 2.2), FastKinect(), 21);
  const SynthFrame f = seq.Render(0);
  const std::vector<Person> people = SegmentPeople(f.frame.depth, 0.001, f.frame.calibration.depth);
  ASSERT_GE(people.size(), 2u);
  // Each of the two largest layers covers most of one ground-truth person and little of the other.
  for (size_t i = 0; i < 2; ++i) {
    const Person& p = people[i];
    int best = 0, total = cv::countNonZero(p.mask);
    for (int id = 1; id <= 2; ++id) best = std::max(best, cv::countNonZero((f.person_mask(p.bbox_px) == id) & p.mask));
    EXPECT_GE(best, 0.9 * total);
    EXPECT_TRUE(p.full_size);
    EXPECT_GT(p.depth_m, 1.3);
  }
}

TEST(HandJson, WritesFieldsAndNullsForRelativeDepth) {
  HandObservation h;
  h.id = 2;
  h.person_id = 1;
  h.bbox_px = {3, 4, 5, 6};
  h.palm_center_px = {5.5, 6.25};
  h.area_px = 17;
  h.contour = {{3, 4}, {7, 4}, {7, 9}};
  const std::string j = HandToJson(h, {.contour = true});
  EXPECT_NE(j.find("\"id\":2"), std::string::npos) << j;
  EXPECT_NE(j.find("\"bbox_px\":[3,4,5,6]"), std::string::npos) << j;
  EXPECT_NE(j.find("\"palm_center_m\":null"), std::string::npos) << j;
  EXPECT_NE(j.find("\"contour\":[[3,4],[7,4],[7,9]]"), std::string::npos) << j;
  EXPECT_EQ(j.find("gesture"), std::string::npos) << j;
  h.gesture = "open";
  h.finger_count = 5;
  const std::string line = FrameHandsToJson(7, 1000, {h});
  EXPECT_NE(line.find("\"frame\":7"), std::string::npos) << line;
  EXPECT_NE(line.find("\"gesture\":\"open\""), std::string::npos) << line;
  EXPECT_EQ(line.find('\n'), std::string::npos);
}

TEST(SegmentationCli, SegmentAndEvalOnASyntheticRecording) {
  test::TempDir tmp("seg_cli");
  const auto rec = tmp / "rec";
  const auto out = tmp / "out";
  ASSERT_EQ(test::RunCli("-q synth --out " + test::ShellQuote(rec) + " --frames 2 --seed 4 --color-size 96x54").code, 0);
  const test::CliResult seg = test::RunCli("-q segment " + test::ShellQuote(rec) + " --out " + test::ShellQuote(out));
  ASSERT_EQ(seg.code, 0) << seg.out;
  EXPECT_NE(seg.out.find("2 frames"), std::string::npos) << seg.out;
  EXPECT_TRUE(std::filesystem::exists(out / "hand_masks" / "000001.png"));
  EXPECT_TRUE(std::filesystem::exists(out / "overlays" / "000000.png"));
  EXPECT_TRUE(std::filesystem::exists(out / "contact_sheet.png"));
  std::ifstream jl(out / "hands.jsonl");
  std::string line;
  int lines = 0;
  while (std::getline(jl, line)) {
    ++lines;
    EXPECT_NE(line.find("\"hands\":["), std::string::npos);
  }
  EXPECT_EQ(lines, 2);
  const test::CliResult ev = test::RunCli("-q eval segment " + test::ShellQuote(rec) + " --method sphere --json");
  ASSERT_EQ(ev.code, 0) << ev.out;
  EXPECT_NE(ev.out.find("\"method\": \"sphere\""), std::string::npos) << ev.out;
  EXPECT_NE(ev.out.find("\"recall\""), std::string::npos) << ev.out;
  EXPECT_EQ(test::RunCli("-q segment " + test::ShellQuote(rec) + " --out " + test::ShellQuote(out) + " --method blob").code, 2);
}

}  // namespace
}  // namespace rgbdhand
