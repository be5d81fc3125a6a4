// Hand shape: mask de-noising, palm centres, the wrist cut and the described hand, on designed
// silhouettes with exact geometry.

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "internal/hand_shape_internal.h"
#include "rgbdhand/error.h"
#include "rgbdhand/hand.h"
#include "rgbdhand/hand_shape.h"
#include "rgbdhand/segmentation.h"
#include "rgbdhand/synth.h"
#include "support/synthetic.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;

/// A designed hand: a palm disc of `palm_r` at `centre`, `fingers` rectangles (width 8, length 30)
/// fanned over [60, 120] degrees around "up", and a forearm band (width 26) going down from the palm
/// to `forearm_to_row` (rows beyond the image are clipped). Rotated by `rotation_deg` about the centre.
cv::Mat DesignedHand(cv::Size size, cv::Point2d centre, int palm_r, int fingers, int forearm_to_row,
                     double rotation_deg = 0) {
  cv::Mat m(size, CV_8UC1, cv::Scalar(0));
  const double rot = rotation_deg * kPi / 180;
  const auto place = [&](cv::Point2d p) {  // p relative to the centre, unrotated; y down
    return cv::Point2d(centre.x + p.x * std::cos(rot) - p.y * std::sin(rot),
                       centre.y + p.x * std::sin(rot) + p.y * std::cos(rot));
  };
  const auto poly = [&](std::vector<cv::Point2d> pts) {
    std::vector<cv::Point> ip;
    for (const cv::Point2d& p : pts) {
      const cv::Point2d q = place(p);
      ip.emplace_back(static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y)));
    }
    cv::fillConvexPoly(m, ip, cv::Scalar(255), cv::LINE_8);
  };
  cv::circle(m, cv::Point(static_cast<int>(std::lround(centre.x)), static_cast<int>(std::lround(centre.y))), palm_r,
             cv::Scalar(255), cv::FILLED, cv::LINE_8);
  for (int i = 0; i < fingers; ++i) {
    const double a = (fingers == 1 ? 90 : 60 + 60.0 * i / (fingers - 1)) * kPi / 180;
    const cv::Point2d dir(std::cos(a), -std::sin(a)), side(std::sin(a), std::cos(a));
    const cv::Point2d base = dir * (palm_r - 4.0), tip = dir * (palm_r + 30.0);
    poly({base + side * 4.0, tip + side * 4.0, tip - side * 4.0, base - side * 4.0});
  }
  const double down = forearm_to_row - centre.y;
  poly({{-13, 0}, {13, 0}, {13, down}, {-13, down}});
  return m;
}

TEST(HandShape, CleanHandMaskFillsHolesDropsSpecksAndShortChains) {
  cv::Mat m(60, 80, CV_8UC1, cv::Scalar(0));
  cv::circle(m, {30, 30}, 18, cv::Scalar(255), cv::FILLED);
  cv::circle(m, {30, 30}, 4, cv::Scalar(0), cv::FILLED);     // a hole
  cv::rectangle(m, {70, 5, 3, 3}, cv::Scalar(255), cv::FILLED);  // a speck
  cv::rectangle(m, {60, 40, 14, 14}, cv::Scalar(255), cv::FILLED);  // a second, mid-sized blob
  const cv::Mat before = m.clone();

  const cv::Mat longest = CleanHandMask(m);
  EXPECT_EQ(cv::norm(m, before, cv::NORM_INF), 0) << "input modified";
  EXPECT_EQ(longest.at<uint8_t>(30, 30), 255) << "hole not filled";
  EXPECT_EQ(longest.at<uint8_t>(6, 71), 0) << "speck kept";
  EXPECT_EQ(longest.at<uint8_t>(47, 67), 0) << "only the longest chain is kept by default";

  HandShapeParams keep_long{.min_chain_fraction = 0.4, .keep_only_longest = false};
  const cv::Mat both = CleanHandMask(m, keep_long);
  EXPECT_EQ(both.at<uint8_t>(47, 67), 255) << "a chain of 0.47 of the longest is kept at fraction 0.4";
  EXPECT_EQ(both.at<uint8_t>(6, 71), 0) << "the speck's chain is short";

  EXPECT_EQ(CleanHandMask(m, HandShapeParams{.closing_kernel_px = 0, .fill_holes = false}).at<uint8_t>(30, 30), 0);
}

TEST(HandShape, ClosingBridgesAOnePixelGapButKeepsTheOutline) {
  cv::Mat m(40, 60, CV_8UC1, cv::Scalar(0));
  cv::rectangle(m, {10, 10, 40, 20}, cv::Scalar(255), cv::FILLED);
  m.col(30).setTo(0);  // a one-pixel crack splits the bar in two
  const cv::Mat closed = CleanHandMask(m);
  EXPECT_EQ(closed.at<uint8_t>(20, 30), 255);
  EXPECT_GE(cv::countNonZero(closed), 40 * 20 - 2) << "the crack's two end pixels may stay open";
  EXPECT_LE(cv::countNonZero(closed), 40 * 20);
  const cv::Mat open = CleanHandMask(m, {.closing_kernel_px = 0});
  EXPECT_EQ(cv::countNonZero(open), 20 * 20) << "without closing only the longest half is kept";
}

TEST(HandShape, PalmCentresOfADiscAreItsCentre) {
  cv::Mat m(80, 100, CV_8UC1, cv::Scalar(0));
  cv::circle(m, {57, 38}, 20, cv::Scalar(255), cv::FILLED);
  const PalmCenter dt = PalmCenterByDistanceTransform(m);
  ASSERT_TRUE(dt.found);
  EXPECT_NEAR(dt.px.x, 57, 0.5);
  EXPECT_NEAR(dt.px.y, 38, 0.5);
  EXPECT_NEAR(dt.radius_px, 20.5, 1.0);
  const PalmCenter er = PalmCenterByErosion(m);
  ASSERT_TRUE(er.found);
  EXPECT_NEAR(er.px.x, 57, 1.0);
  EXPECT_NEAR(er.px.y, 38, 1.0);
  EXPECT_FALSE(PalmCenterByDistanceTransform(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0))).found);
}

/// The erosion palm centre as the paper describes it, literally: erode with a 3x3 cross until the
/// area left is at most `stop_fraction` of the mask's (or the next erosion would empty it), then
/// the centroid of the largest piece left (its pixel nearest the centroid when outside it).
cv::Point2d ErosionCentreByIteratedErosion(const cv::Mat& mask, double stop_fraction) {
  cv::Mat current;
  cv::copyMakeBorder(mask, current, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3));
  const int area = cv::countNonZero(current);
  int current_area = area;
  while (current_area > stop_fraction * area) {
    cv::Mat next;
    cv::erode(current, next, kernel);
    const int next_area = cv::countNonZero(next);
    if (next_area == 0) break;
    current = next;
    current_area = next_area;
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(current, labels, stats, centroids, 8, CV_32S);
  int best = 1;
  for (int i = 2; i < n; ++i) {
    if (stats.at<int>(i, cv::CC_STAT_AREA) > stats.at<int>(best, cv::CC_STAT_AREA)) best = i;
  }
  cv::Point2d c(centroids.at<double>(best, 0), centroids.at<double>(best, 1));
  cv::Point pixel(static_cast<int>(std::lround(c.x)), static_cast<int>(std::lround(c.y)));
  if (labels.at<int>(pixel) != best) {
    double best_e = 1e300;
    for (int r = 0; r < labels.rows; ++r) {
      for (int col = 0; col < labels.cols; ++col) {
        const double e = (col - c.x) * (col - c.x) + (r - c.y) * (r - c.y);
        if (labels.at<int>(r, col) == best && e < best_e) best_e = e, pixel = {col, r};
      }
    }
    c = pixel;
  }
  return c - cv::Point2d(1, 1);
}

TEST(HandShape, ErosionPalmCentreIsTheIteratedCrossErosionExactly) {
  // PalmCenterByErosion reads every erosion's area off one L1 distance transform; it must give the
  // literal iteration's centre on shapes that split, hold holes and reach the border, and on a
  // mask too large for 8-bit distances.
  cv::RNG rng(5);
  for (int trial = 0; trial < 40; ++trial) {
    const bool large = trial >= 37;
    const cv::Size size = large ? cv::Size(620, 560) : cv::Size(rng.uniform(20, 120), rng.uniform(20, 120));
    cv::Mat m(size, CV_8UC1, cv::Scalar(0));
    for (int k = rng.uniform(1, 6); k-- > 0;) {
      const cv::Point c(rng.uniform(0, size.width), rng.uniform(0, size.height));
      const cv::Size axes(rng.uniform(2, size.width / 2 + 3), rng.uniform(2, size.height / 2 + 3));
      cv::ellipse(m, c, axes, rng.uniform(0.0, 180.0), 0, 360, cv::Scalar(k % 4 == 3 ? 0 : 255), cv::FILLED);
    }
    if (cv::countNonZero(m) == 0) continue;
    const double stop = trial % 3 == 0 ? 0.05 : rng.uniform(0.01, 0.6);
    const PalmCenter got = PalmCenterByErosion(m, stop);
    ASSERT_TRUE(got.found) << "trial " << trial;
    const cv::Point2d want = ErosionCentreByIteratedErosion(m, stop);
    EXPECT_NEAR(got.px.x, want.x, 1e-9) << "trial " << trial;
    EXPECT_NEAR(got.px.y, want.y, 1e-9) << "trial " << trial;
  }
}

TEST(HandShape, PalmCentreOfAHandIsInThePalmNotOnTheFingers) {
  const cv::Mat m = DesignedHand({160, 140}, {80, 70}, 22, 5, 139);
  for (const PalmCenter& p : {PalmCenterByDistanceTransform(m), PalmCenterByErosion(m)}) {
    ASSERT_TRUE(p.found);
    EXPECT_NEAR(p.px.x, 80, 2.5);
    EXPECT_NEAR(p.px.y, 70, 4.0);
  }
}

TEST(HandShape, PalmCentreWorksOnAnRoiView) {
  cv::Mat m(50, 50, CV_8UC1, cv::Scalar(0));
  cv::circle(m, {20, 25}, 10, cv::Scalar(255), cv::FILLED);
  const cv::Mat roi = test::AsRoi(m);
  ASSERT_FALSE(roi.isContinuous());
  const PalmCenter p = PalmCenterByDistanceTransform(roi);
  EXPECT_NEAR(p.px.x, 20, 0.5);
  EXPECT_NEAR(p.px.y, 25, 0.5);
}

TEST(HandShape, DescribeHandCutsTheForearmEnteringFromTheBorder) {
  const cv::Mat m = DesignedHand({160, 160}, {80, 70}, 22, 5, 159);
  const auto hand = DescribeHand(m, {0, 0, m.cols, m.rows}, {});
  ASSERT_TRUE(hand.has_value());
  EXPECT_TRUE(hand->wrist_found);
  EXPECT_NEAR(hand->palm_center_dt_px.x, 80, 2.5);
  EXPECT_NEAR(hand->palm_center_dt_px.y, 70, 4.0);
  EXPECT_NEAR(hand->palm_radius_px, 22.5, 2.0);
  // The reported centre is the inscribed circle's, moved towards the wrist.
  const HandShapeParams defaults;
  EXPECT_NEAR(hand->palm_center_px.x, hand->palm_center_dt_px.x, 0.5);
  EXPECT_NEAR(hand->palm_center_px.y, hand->palm_center_dt_px.y + defaults.palm_center_wrist_shift_palm_radii * hand->palm_radius_px, 0.5);
  const auto unshifted = DescribeHand(m, {0, 0, m.cols, m.rows}, {}, {.palm_center_wrist_shift_palm_radii = 0});
  ASSERT_TRUE(unshifted.has_value());
  EXPECT_EQ(unshifted->palm_center_px, unshifted->palm_center_dt_px);
  // Nothing is left below the cut line (wrist_cut_palm_radii palm radii below the centre), and the
  // mask reaches it.
  const int cut_row = static_cast<int>(hand->palm_center_dt_px.y + defaults.wrist_cut_palm_radii * hand->palm_radius_px) + 1;
  EXPECT_LE(hand->bbox_px.br().y, cut_row + 1);
  EXPECT_GE(hand->bbox_px.br().y, cut_row - 2);
  EXPECT_LT(hand->bbox_px.br().y, 125);
  // With the segmenter's rule the forearm (26 px), narrower than 0.7 palm widths already inside the
  // palm circle, nearer than the fixed cut, leaves the fixed cut; the centre is placed
  // palm_center_from_wrist_palm_radii palm radii above the wrist line.
  const HandShapeParams frames = SegmentationParams{}.shape;
  ASSERT_GT(frames.wrist_narrowing_fraction, 0);
  const auto narrowing = DescribeHand(m, {0, 0, m.cols, m.rows}, {}, frames);
  ASSERT_TRUE(narrowing.has_value());
  EXPECT_EQ(narrowing->bbox_px, hand->bbox_px);
  EXPECT_NEAR(narrowing->palm_center_px.x, hand->palm_center_dt_px.x, 0.5);
  EXPECT_NEAR(narrowing->palm_center_px.y,
              narrowing->bbox_px.br().y - frames.palm_center_from_wrist_palm_radii * narrowing->palm_radius_px, 1.5);
  EXPECT_NEAR(hand->axis_dir.x, 0, 0.1);
  EXPECT_NEAR(hand->axis_dir.y, -1, 0.05);
  // The contour starts at the right wrist end, walks around the fingers, and reaches the left one.
  ASSERT_GT(hand->wrist_b_index, 0);
  EXPECT_GT(hand->wrist_a_px.x, 80);
  EXPECT_LT(hand->wrist_b_px.x, 80);
  EXPECT_NEAR(hand->wrist_a_px.x - hand->wrist_b_px.x, 26, 3);
  EXPECT_EQ(cv::Point2d(hand->contour.front()), hand->wrist_a_px);
  EXPECT_EQ(cv::Point2d(hand->contour[static_cast<size_t>(hand->wrist_b_index)]), hand->wrist_b_px);
  int min_row = 1000;
  for (int i = 0; i <= hand->wrist_b_index; ++i) min_row = std::min(min_row, hand->contour[static_cast<size_t>(i)].y);
  EXPECT_LT(min_row, 70 - 22 - 20) << "the walk a -> b passes the fingertips";
  // Without depth there are no metric measures.
  EXPECT_FALSE(hand->metric);
  EXPECT_TRUE(std::isnan(hand->palm_center_m.x));
  EXPECT_EQ(hand->area_px, cv::countNonZero(hand->mask));
}

/// Fingers held together: one block as wide as the palm (36 px) from row -36 to the knuckles at 0,
/// the palm from 0 to the wrist at row 40, and a forearm 22 px wide from the wrist down through
/// the bottom border; rows relative to `knuckles_row`, centred on column 60.
cv::Mat FlatHand(int knuckles_row) {
  cv::Mat m(180, 120, CV_8UC1, cv::Scalar(0));
  cv::rectangle(m, cv::Rect(42, knuckles_row - 36, 36, 76), cv::Scalar(255), cv::FILLED);
  cv::rectangle(m, cv::Rect(49, knuckles_row + 40, 22, 180), cv::Scalar(255), cv::FILLED);
  return m;
}

TEST(HandShape, WristCutAtTheNarrowingOfAFlatHand) {
  // The inscribed circle (radius 18) slides along the whole 76 px block, so the distance maximum's
  // plateau is centred near the knuckles, and a cut 1.5 radii below it runs through the palm.
  const cv::Mat m = FlatHand(60);
  const auto hand = DescribeHand(m, {0, 0, m.cols, m.rows}, {}, SegmentationParams{}.shape);
  ASSERT_TRUE(hand.has_value());
  ASSERT_TRUE(hand->wrist_found);
  EXPECT_NEAR(hand->palm_radius_px, 18, 1.5);
  EXPECT_NEAR(hand->axis_dir.y, -1, 0.02);
  // Cut where the forearm begins: the whole palm is kept, no forearm row.
  EXPECT_NEAR(hand->bbox_px.br().y, 100, 1);
  EXPECT_EQ(hand->bbox_px.y, 24);
  // The palm centre is the palm's middle (row 80), not the block's.
  EXPECT_NEAR(hand->palm_center_px.x, 59.5, 1);
  EXPECT_NEAR(hand->palm_center_px.y, 80, 2);
  // The wrist ends lie at the wrist line (within the band of 0.15 radii the ends are chosen in).
  EXPECT_NEAR(hand->wrist_a_px.y, 98, 3);
  EXPECT_NEAR(hand->wrist_b_px.y, 98, 3);

  // The fixed cut alone (HandShapeParams' defaults), and the centre shifted from the inscribed
  // circle: into the palm.
  const auto fixed = DescribeHand(m, {0, 0, m.cols, m.rows}, {});
  ASSERT_TRUE(fixed.has_value());
  EXPECT_LT(fixed->bbox_px.br().y, 96) << "the fixed cut runs through the palm";
  EXPECT_LT(fixed->palm_center_px.y, 76);
}

TEST(HandShape, WristCutNeverFartherThanTheMaximum) {
  // A mask as wide as the palm all the way down never narrows: the cut stops at
  // wrist_cut_max_palm_radii radii; below wrist_cut_palm_radii the fixed cut stands.
  cv::Mat m(200, 120, CV_8UC1, cv::Scalar(0));
  cv::rectangle(m, cv::Rect(42, 20, 36, 180), cv::Scalar(255), cv::FILLED);
  // The first centre is the middle of the plateau (rows 36..183): row 109.5; radius 18.
  const auto far = DescribeHand(m, {0, 0, m.cols, m.rows}, {},
                                {.wrist_narrowing_fraction = 0.7, .wrist_cut_max_palm_radii = 2.5}, cv::Point2d(60, 199));
  const auto near = DescribeHand(m, {0, 0, m.cols, m.rows}, {},
                                 {.wrist_narrowing_fraction = 0.7, .wrist_cut_max_palm_radii = 0.5}, cv::Point2d(60, 199));
  ASSERT_TRUE(far.has_value() && near.has_value());
  ASSERT_TRUE(far->wrist_found && near->wrist_found);
  EXPECT_NEAR(far->bbox_px.br().y, 109.5 + 2.5 * 18, 2.5);
  EXPECT_NEAR(near->bbox_px.br().y, 109.5 + 1.5 * 18, 2.5);
  EXPECT_THAT(HandShapeParams{.wrist_cut_max_palm_radii = 5}.Validate(),
              testing::Contains(HasSubstr("wrist_cut_max_palm_radii")));
  EXPECT_THAT(HandShapeParams{.wrist_narrowing_fraction = 1}.Validate(),
              testing::Contains(HasSubstr("wrist_narrowing_fraction")));
  EXPECT_THAT(HandShapeParams{.palm_center_from_wrist_palm_radii = -1}.Validate(),
              testing::Contains(HasSubstr("palm_center_from_wrist_palm_radii")));
}

TEST(HandShape, DescribeHandFollowsARotatedHand) {
  // Fingers to the image right; the forearm leaves through the left border.
  const cv::Mat m = DesignedHand({160, 160}, {80, 80}, 22, 4, 159, 90);
  const auto hand = DescribeHand(m, {0, 0, m.cols, m.rows}, {});
  ASSERT_TRUE(hand.has_value());
  EXPECT_TRUE(hand->wrist_found);
  EXPECT_NEAR(hand->axis_dir.x, 1, 0.05);
  EXPECT_NEAR(hand->axis_dir.y, 0, 0.1);
  EXPECT_GT(hand->bbox_px.x, 30) << "forearm removed";
}

TEST(HandShape, ArmHintChoosesTheForearmSide) {
  // A hand in the middle of the image with a long forearm upwards and short fingers downwards:
  // only the hint says which end is the arm.
  cv::Mat m(200, 120, CV_8UC1, cv::Scalar(0));
  cv::circle(m, {60, 120}, 20, cv::Scalar(255), cv::FILLED);
  cv::rectangle(m, {48, 40, 24, 80}, cv::Scalar(255), cv::FILLED);  // forearm up to row 40
  for (int i = 0; i < 4; ++i) cv::rectangle(m, {42 + 10 * i, 130, 7, 30}, cv::Scalar(255), cv::FILLED);
  const auto up = DescribeHand(m, {0, 0, m.cols, m.rows}, {}, {}, cv::Point2d(60, 45));
  ASSERT_TRUE(up.has_value());
  EXPECT_NEAR(up->axis_dir.y, 1, 0.05) << "fingers point down";
  EXPECT_GT(up->bbox_px.y, 80) << "forearm cut";
  const auto down = DescribeHand(m, {0, 0, m.cols, m.rows}, {}, {}, cv::Point2d(60, 170));
  ASSERT_TRUE(down.has_value());
  EXPECT_NEAR(down->axis_dir.y, -1, 0.05);
}

TEST(HandShape, NoCutWhenTheMaskEndsAtTheWrist) {
  const cv::Mat m = DesignedHand({160, 160}, {80, 80}, 22, 5, 100);  // forearm stub ends 20 px below
  const auto hand = DescribeHand(m, {0, 0, m.cols, m.rows}, {}, {.wrist_cut_palm_radii = 1.2});
  ASSERT_TRUE(hand.has_value());
  EXPECT_FALSE(hand->wrist_found);
  EXPECT_NEAR(hand->wrist_a_px.y, 100, 2);
  EXPECT_NEAR(hand->wrist_b_px.y, 100, 2);
}

// The small test calibration with a 160x160 depth image centred on (79.5, 79.5).
RgbdCalibration Calibration160() {
  RgbdCalibration calib = test::SmallCalibration();  // depth 64x48
  calib.depth.width = 160;
  calib.depth.height = 160;
  calib.depth.cx = 79.5;
  calib.depth.cy = 79.5;
  return calib;
}

TEST(HandShape, MetricMeasuresFromAPlane) {
  const RgbdCalibration calib = Calibration160();
  const cv::Mat depth = test::PlaneDepth(calib.depth, 0.8, 0.001);
  const cv::Mat full = DesignedHand({160, 160}, {80, 70}, 22, 5, 159);
  // The segmenter's ROI: the hand's bounding box, with a hint on the forearm.
  const cv::Rect box = cv::boundingRect(full);
  const auto hand = DescribeHand(full(box), box, {depth, 0.001, calib.depth}, {.palm_depth_offset_m = 0},
                                 cv::Point2d(80, 150));
  ASSERT_TRUE(hand.has_value());
  ASSERT_TRUE(hand->metric);
  EXPECT_NEAR(hand->mean_depth_m, 0.8, 1e-9);
  EXPECT_NEAR(hand->palm_center_m.z, 0.8, 1e-9);
  EXPECT_NEAR(hand->palm_center_m.x, (hand->palm_center_px.x - 79.5) * 0.8 / calib.depth.fx, 1e-9);
  EXPECT_NEAR(hand->palm_radius_m, hand->palm_radius_px * 0.8 / calib.depth.fx, 1e-12);
  EXPECT_NEAR(hand->area_m2, hand->area_px * 0.64 / (calib.depth.fx * calib.depth.fy), 1e-12);
  EXPECT_NEAR(hand->mean_depth_units, 800, 1e-9);
  // By default the centre lies half a palm's thickness behind the surface, along the viewing ray.
  const auto inside = DescribeHand(full(box), box, {depth, 0.001, calib.depth}, {}, cv::Point2d(80, 150));
  ASSERT_TRUE(inside.has_value());
  EXPECT_NEAR(cv::norm(inside->palm_center_m) - cv::norm(hand->palm_center_m), 0.015, 1e-9);
  EXPECT_NEAR(inside->palm_center_m.x / inside->palm_center_m.z, hand->palm_center_m.x / hand->palm_center_m.z, 1e-12);
  // The painted label image puts the hand where its bbox says.
  HandObservation labelled = *hand;
  labelled.id = 3;
  const cv::Mat labels = PaintHandLabels({labelled}, {160, 160});
  EXPECT_EQ(cv::countNonZero(labels), hand->area_px);
  EXPECT_EQ(labels.at<uint8_t>(static_cast<int>(hand->palm_center_px.y), static_cast<int>(hand->palm_center_px.x)),
            3);
}

// The wrist crease (HandShapeParams::wrist_crease_m): a block of fingers held together and the palm
// (36 px, rows 20..95), a forearm 22 px wide from row 96 through the bottom border, all at 0.8 m.
// The narrowing cut keeps rows up to 96; a groove 4 mm deep across the forearm at row 102, within
// one palm radius beyond, moves the cut there (the groove's row stays).
TEST(HandShape, WristCutMovesToTheDepthCrease) {
  const RgbdCalibration calib = Calibration160();
  cv::Mat m(160, 160, CV_8UC1, cv::Scalar(0));
  cv::rectangle(m, cv::Rect(62, 20, 36, 76), cv::Scalar(255), cv::FILLED);
  cv::rectangle(m, cv::Rect(69, 96, 22, 64), cv::Scalar(255), cv::FILLED);
  const cv::Mat flat = test::PlaneDepth(calib.depth, 0.8, 0.001);
  const auto groove = [&](int row, uint16_t deeper) {
    cv::Mat d = flat.clone();
    d.row(row) += cv::Scalar(deeper);
    return d;
  };
  const cv::Point2d hint(80, 155);
  const HandShapeParams params = SegmentationParams{}.shape;
  ASSERT_GT(params.wrist_crease_m, 0);
  const auto bottom = [&](const cv::Mat& depth, double unit_m, const HandShapeParams& p) {
    const auto hand = DescribeHand(m, {0, 0, m.cols, m.rows}, HandDepth{depth, unit_m, calib.depth}, p, hint);
    EXPECT_TRUE(hand && hand->wrist_found);
    return hand ? hand->bbox_px.br().y : -1;
  };
  // No crease: the narrowing's cut, at the forearm's first row.
  EXPECT_EQ(bottom(flat, 0.001, params), 97);
  EXPECT_EQ(bottom(flat, 0.001, {.wrist_narrowing_fraction = 0.7}), 97);
  // The groove: the cut moves to it.
  EXPECT_EQ(bottom(groove(102, 4), 0.001, params), 103);
  const auto hand = DescribeHand(m, {0, 0, m.cols, m.rows}, HandDepth{groove(102, 4), 0.001, calib.depth}, params, hint);
  ASSERT_TRUE(hand.has_value());
  EXPECT_NEAR(hand->wrist_a_px.y, 102, 3);  // within the band the ends are chosen in
  EXPECT_NEAR(hand->wrist_b_px.y, 102, 3);
  // Left alone: a groove shallower than wrist_crease_m, one beyond the search (more than one palm
  // radius past the cut), relative depth, and the rule off.
  EXPECT_EQ(bottom(groove(102, 2), 0.001, params), 97);
  EXPECT_EQ(bottom(groove(102, 4), 0.001, {.wrist_narrowing_fraction = 0.7}), 97);
  EXPECT_EQ(bottom(groove(130, 4), 0.001, params), 97);
  EXPECT_EQ(bottom(groove(102, 4), 0, params), 97);
  EXPECT_THAT(HandShapeParams{.wrist_crease_m = -0.001}.Validate(), testing::Contains(HasSubstr("wrist_crease_m")));
  EXPECT_THAT(HandShapeParams{.wrist_crease_beyond_palm_radii = 3}.Validate(),
              testing::Contains(HasSubstr("wrist_crease_beyond_palm_radii")));
}

// The forearm behind a raised hand (HandShapeParams::wrist_step_m): a palm (radius 22 at row 70),
// four fingers up, and a forearm stub down to row 110, 7 px past the fixed cut line: too little
// for a cut when the forearm side is inferred from the shape. Where the stub lies 15 mm behind the
// hand, it is cut off at the palm's edge (row 92 is the palm's last).
TEST(HandShape, UnhintedHandCutWhereItsForearmStepsBack) {
  const RgbdCalibration calib = Calibration160();
  const cv::Mat m = DesignedHand({160, 160}, {80, 70}, 22, 4, 110);
  const cv::Mat flat = test::PlaneDepth(calib.depth, 0.8, 0.001);
  const auto stepped = [&](int from_row, uint16_t deeper) {
    cv::Mat d = flat.clone();
    d.rowRange(from_row, d.rows) += cv::Scalar(deeper);
    return d;
  };
  const HandShapeParams params = SegmentationParams{}.shape;
  ASSERT_GT(params.wrist_step_m, 0);
  const auto describe = [&](const cv::Mat& depth, double unit_m, const HandShapeParams& p) {
    return DescribeHand(m, {0, 0, m.cols, m.rows}, HandDepth{depth, unit_m, calib.depth}, p);
  };
  const auto kept = describe(flat, 0.001, params);
  ASSERT_TRUE(kept.has_value());
  EXPECT_FALSE(kept->wrist_found) << "no step: the stub stays";
  EXPECT_EQ(kept->bbox_px.br().y, 111);
  const auto cut = describe(stepped(93, 15), 0.001, params);
  ASSERT_TRUE(cut.has_value());
  EXPECT_TRUE(cut->wrist_found);
  EXPECT_EQ(cut->bbox_px.br().y, 93);
  EXPECT_NEAR(cut->axis_dir.y, -1, 0.05);
  // Left alone: a smaller step, a step within one palm radius of the centre (curled fingers in
  // front of a fist's palm look like that), relative depth, and the rule off.
  for (const auto& hand : {describe(stepped(93, 5), 0.001, params), describe(stepped(85, 15), 0.001, params),
                           describe(stepped(93, 15), 0, params),
                           describe(stepped(93, 15), 0.001, {.wrist_narrowing_fraction = 0.7})}) {
    ASSERT_TRUE(hand.has_value());
    EXPECT_EQ(hand->bbox_px.br().y, 111);
  }
  EXPECT_THAT(HandShapeParams{.wrist_step_m = 0.5}.Validate(), testing::Contains(HasSubstr("wrist_step_m")));
}

// The palm-only description (internal::DescribePalm, the segmenter's second pass on a far palm):
// DescribeHand's centre, radius, box, mask and metric measures exactly, without the contour.
TEST(HandShape, PalmOnlyDescriptionIsDescribeHandWithoutTheContour) {
  const RgbdCalibration calib = Calibration160();
  const cv::Mat depth = test::PlaneDepth(calib.depth, 0.8, 0.001);
  const cv::Mat full = DesignedHand({160, 160}, {80, 70}, 22, 5, 159, 20);
  const cv::Rect box = cv::boundingRect(full);
  const HandDepth hd{depth, 0.001, calib.depth};
  const HandShapeParams params = SegmentationParams{}.shape;
  const auto hand = DescribeHand(full(box), box, hd, params, cv::Point2d(80, 150));
  const auto palm = internal::DescribePalm(full(box), box, hd, params, cv::Point2d(80, 150));
  ASSERT_TRUE(hand && palm);
  EXPECT_FALSE(hand->contour.empty());
  EXPECT_TRUE(palm->contour.empty());
  EXPECT_EQ(palm->wrist_b_index, 0);
  EXPECT_EQ(palm->palm_center_px, hand->palm_center_px);
  EXPECT_EQ(palm->palm_center_m, hand->palm_center_m);
  EXPECT_EQ(palm->palm_center_dt_px, hand->palm_center_dt_px);
  EXPECT_EQ(palm->palm_radius_px, hand->palm_radius_px);
  EXPECT_EQ(palm->palm_radius_m, hand->palm_radius_m);
  EXPECT_EQ(palm->wrist_found, hand->wrist_found);
  EXPECT_EQ(palm->axis_dir, hand->axis_dir);
  EXPECT_EQ(palm->bbox_px, hand->bbox_px);
  EXPECT_EQ(palm->area_m2, hand->area_m2);
  EXPECT_EQ(cv::countNonZero(palm->mask != hand->mask), 0);
  // With the erosion centre as the one used, it is computed and the same.
  HandShapeParams erosion = params;
  erosion.palm_center = PalmCenterMethod::kErosion;
  const auto he = DescribeHand(full(box), box, hd, erosion, cv::Point2d(80, 150));
  const auto pe = internal::DescribePalm(full(box), box, hd, erosion, cv::Point2d(80, 150));
  ASSERT_TRUE(he && pe);
  EXPECT_EQ(pe->palm_center_erosion_px, he->palm_center_erosion_px);
  EXPECT_EQ(pe->palm_center_px, he->palm_center_px);
}

// The palm surface behind which the metric centre lies: a designed hand on a plane at 0.8 m whose
// palm disc's middle (0.6 palm radii) stands 4 cm nearer, as a fist's curled fingers do. The
// surface is taken from the disc's outer part (0.7..1 radii, at 0.8 m), not from the middle; with
// palm_surface_ring_from = 0 it is the middle's 0.76 m. A middle that lies behind the outer part (a
// hollow) keeps its own depth: the rule only moves the surface back.
TEST(HandShape, PalmSurfaceIsTheOuterPalmDiscWhenSomethingStandsBeforeItsMiddle) {
  const RgbdCalibration calib = Calibration160();
  const cv::Mat plane = test::PlaneDepth(calib.depth, 0.8, 0.001);
  const cv::Mat full = DesignedHand({160, 160}, {80, 70}, 22, 5, 159);
  const cv::Rect box = cv::boundingRect(full);
  const HandShapeParams at_surface{.palm_depth_offset_m = 0};
  const auto flat = DescribeHand(full(box), box, {plane, 0.001, calib.depth}, at_surface, cv::Point2d(80, 150));
  ASSERT_TRUE(flat.has_value());
  EXPECT_NEAR(flat->palm_center_m.z, 0.8, 1e-9);
  const auto WithMiddleAt = [&](uint16_t middle_mm) {
    cv::Mat depth = plane.clone();
    cv::circle(depth, cv::Point(cvRound(flat->palm_center_px.x), cvRound(flat->palm_center_px.y)),
               cvRound(0.6 * flat->palm_radius_px), cv::Scalar(middle_mm), cv::FILLED);
    return depth;
  };
  const cv::Mat fist = WithMiddleAt(760);
  const auto a = DescribeHand(full(box), box, {fist, 0.001, calib.depth}, at_surface, cv::Point2d(80, 150));
  ASSERT_TRUE(a.has_value());
  EXPECT_EQ(a->palm_center_px, flat->palm_center_px);
  EXPECT_NEAR(a->palm_center_m.z, 0.8, 1e-9);
  HandShapeParams middle_only = at_surface;
  middle_only.palm_surface_ring_from = 0;
  const auto b = DescribeHand(full(box), box, {fist, 0.001, calib.depth}, middle_only, cv::Point2d(80, 150));
  ASSERT_TRUE(b.has_value());
  EXPECT_NEAR(b->palm_center_m.z, 0.76, 1e-9);
  const auto hollow = DescribeHand(full(box), box, {WithMiddleAt(840), 0.001, calib.depth}, at_surface,
                                   cv::Point2d(80, 150));
  ASSERT_TRUE(hollow.has_value());
  EXPECT_NEAR(hollow->palm_center_m.z, 0.84, 1e-9);
  HandShapeParams bad;
  bad.palm_surface_ring_from = 1;
  ASSERT_EQ(bad.Validate().size(), 1u);
  EXPECT_NE(bad.Validate()[0].find("palm_surface_ring_from"), std::string::npos);
}

TEST(HandShape, RelativeDepthGivesNoMetricMeasures) {
  cv::Mat depth(160, 160, CV_16UC1, cv::Scalar(40));
  const cv::Mat m = DesignedHand({160, 160}, {80, 70}, 22, 5, 159);
  const auto hand = DescribeHand(m, {0, 0, 160, 160}, {depth, 0.0, {}});
  ASSERT_TRUE(hand.has_value());
  EXPECT_FALSE(hand->metric);
  EXPECT_TRUE(std::isnan(hand->mean_depth_m));
  EXPECT_NEAR(hand->mean_depth_units, 40, 1e-9);
  EXPECT_TRUE(hand->wrist_found) << "the fingers tell the forearm side";
}

TEST(HandShape, GroundTruthHandMasksOfSyntheticScenesStayWholeAndPointToTheFingers) {
  // Wrist-cut ground-truth masks (no forearm, no hint): nothing more is cut, the palm centre lies
  // within a palm radius of the truth, and the hand axis points to the middle fingertip.
  SynthParams params;
  params.frames = 8;
  params.gestures = {Gesture::kOpen, Gesture::kV, Gesture::kFour};
  params.person_min_depth_m = 1.0;
  params.person_max_depth_m = 1.6;
  const SynthSequence seq(params, PresetCalibration(CameraPreset::kKinectV2), 21);
  int hands = 0;
  for (int i = 0; i < seq.size(); ++i) {
    const SynthFrame f = seq.Render(i);
    for (const HandGroundTruth& h : f.ground_truth.hands) {
      const cv::Mat gt = f.hand_mask == h.id;
      const auto hand = test::DescribeTruthHand(f, h.id);
      ASSERT_TRUE(hand.has_value());
      ++hands;
      const cv::Mat got = PaintHandLabels({[&] { HandObservation o = *hand; o.id = 1; return o; }()}, gt.size()) > 0;
      const double iou = double(cv::countNonZero(got & gt)) / cv::countNonZero(got | gt);
      EXPECT_GT(iou, 0.9) << "frame " << i << " hand " << h.id;
      const cv::Point2d truth(h.palm_center_px.col, h.palm_center_px.row);
      EXPECT_LT(cv::norm(hand->palm_center_px - truth), hand->palm_radius_px) << "frame " << i;
      const auto& tip = h.fingertips[static_cast<size_t>(Finger::kMiddle)].pixel;
      const cv::Point2d to_tip(tip.col - truth.x, tip.row - truth.y);
      EXPECT_GT(to_tip.dot(hand->axis_dir), 0.7 * cv::norm(to_tip)) << "frame " << i;
      EXPECT_TRUE(hand->metric);
      EXPECT_NEAR(hand->palm_center_m.z, h.palm_center_m[2], 0.05) << "frame " << i;
    }
  }
  EXPECT_GE(hands, 8);
}

TEST(HandShape, EmptyAndInvalidInput) {
  const cv::Mat empty(30, 30, CV_8UC1, cv::Scalar(0));
  EXPECT_FALSE(DescribeHand(empty, {0, 0, 30, 30}, {}).has_value());
  try {
    DescribeHand(cv::Mat(30, 30, CV_16UC1, cv::Scalar(1)), {0, 0, 30, 30}, {});
    FAIL() << "a 16-bit mask was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("DescribeHand: mask must be CV_8UC1"));
  }
  EXPECT_THROW(DescribeHand(empty, {0, 0, 20, 30}, {}), InvalidArgument);
  try {
    CleanHandMask(empty, {.closing_kernel_px = 4, .wrist_cut_palm_radii = 9});
    FAIL() << "invalid params accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("closing_kernel_px"));
    EXPECT_THAT(e.what(), HasSubstr("wrist_cut_palm_radii")) << "every problem is listed";
  }
  // A box outside the depth image.
  cv::Mat depth(20, 20, CV_16UC1, cv::Scalar(500));
  EXPECT_THROW(DescribeHand(empty, {0, 0, 30, 30}, {depth, 0.001, {}}), InvalidArgument);
  EXPECT_EQ(ToString(PalmCenterMethod::kErosion), "erosion");
  EXPECT_EQ(PalmCenterMethodFromString("dt"), PalmCenterMethod::kDistanceTransform);
  EXPECT_FALSE(PalmCenterMethodFromString("centroid").has_value());
}

// One random test shape of `kind` drawn into `raw` (255 on 0): 0 an ellipse, 1 a rotated
// rectangle, 2 a thick diagonal bar, 3 a palm with an arm to the right border and a second blob;
// half axes from `min_size` to 30 px around a centre near (60, 60), which is returned.
cv::Point2f DrawTestShape(cv::Mat& raw, cv::RNG& rng, int kind, float min_size) {
  const cv::Point2f c(60 + rng.uniform(-3.f, 3.f), 60 + rng.uniform(-3.f, 3.f));
  const float a = rng.uniform(min_size, 30.f), b = rng.uniform(min_size, 30.f), angle = rng.uniform(0.f, 180.f);
  switch (kind) {
    case 0: cv::ellipse(raw, cv::RotatedRect(c, {2 * a, 2 * b}, angle), cv::Scalar(255), cv::FILLED); break;
    case 1: {
      cv::Point2f corners[4];
      cv::RotatedRect(c, {2 * a, 2 * b}, angle).points(corners);
      std::vector<cv::Point> poly(corners, corners + 4);
      cv::fillConvexPoly(raw, poly, cv::Scalar(255));
      break;
    }
    case 2: cv::line(raw, {10, 10}, {110, 110}, cv::Scalar(255), int(a)); break;
    default:
      cv::circle(raw, c, int(a) + 4, cv::Scalar(255), cv::FILLED);
      cv::line(raw, c, {raw.cols - 2, int(c.y)}, cv::Scalar(255), std::max(2, int(b)));
      cv::circle(raw, {20, 100}, int(b / 2) + 2, cv::Scalar(255), cv::FILLED);
      break;
  }
  return c;
}

// The exact distances near the maximum, from the transform of the candidates' box alone, are the
// whole transform's: the maximum, every pixel of the plateau (what MaxOfDistance reads) and the
// kept pixels, on the shapes of the closing-kernel test plus ones with a long arm and two blobs
// (the box is then much smaller than the mask's).
TEST(HandShape, DistancesNearTheMaximumAreTheWholeTransforms) {
  cv::RNG rng(13);
  int smaller = 0;
  for (int i = 0; i < 300; ++i) {
    cv::Mat raw(120, 140, CV_8UC1, cv::Scalar(0));
    const cv::Point2f c = DrawTestShape(raw, rng, i % 4, 2.f);
    raw.row(0).setTo(0), raw.row(raw.rows - 1).setTo(0), raw.col(0).setTo(0), raw.col(raw.cols - 1).setTo(0);
    cv::Mat full;
    cv::distanceTransform(raw, full, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    double max_full = 0;
    cv::minMaxLoc(full, nullptr, &max_full);
    const cv::Mat l1 = internal::CityBlock(raw);
    ASSERT_EQ(l1.type(), CV_8U);
    const cv::Point keep(int(c.x) + 1, int(c.y));
    for (const double plateau : {0.5, 0.9, 1.0}) {
      const internal::NearMaxDistance near = internal::DistanceNearMax(raw, l1, plateau, {keep});
      double max_near = 0;
      cv::minMaxLoc(near.dist, nullptr, &max_near);
      ASSERT_EQ(max_near, max_full) << "shape " << i;
      const float threshold = static_cast<float>(max_full * plateau) - 1e-4f;
      int computed = 0;
      for (int r = 0; r < raw.rows; ++r) {
        for (int col = 0; col < raw.cols; ++col) {
          const float f = full.at<float>(r, col), n = near.At({col, r});
          if (f >= threshold) {
            ASSERT_EQ(n, f) << "plateau pixel " << col << "," << r << " shape " << i;
          }
          if (n != 0) {
            ASSERT_EQ(n, f) << "computed pixel " << col << "," << r << " shape " << i;
          }
          computed += n != 0;
        }
      }
      ASSERT_EQ(near.At(keep), full.at<float>(keep)) << "shape " << i;
      smaller += computed < cv::countNonZero(raw);
    }
  }
  EXPECT_GT(smaller, 600);  // most of the time only part of the mask is computed
}

// The closing kernel from the bracketing city-block transform is the one the exact transform
// gives, on palms of every size around the kernel's steps (radius 12.5 px for 5, 17.5 for 7) and
// on shapes where the two transforms differ most (thin diagonal bars, squares).
TEST(HandShape, ClosingKernelIsTheOneTheExactPalmRadiusGives) {
  cv::RNG rng(12);
  int exact_needed = 0, cheap = 0;
  for (int i = 0; i < 300; ++i) {
    cv::Mat raw(120, 120, CV_8UC1, cv::Scalar(0));  // a zero border all round, as DescribeHand pads
    DrawTestShape(raw, rng, i % 3, 4.f);
    cv::Mat dist;
    cv::distanceTransform(raw, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    double r = 0;
    cv::minMaxLoc(dist, nullptr, &r);
    cv::Mat l1;
    cv::distanceTransform(raw, l1, cv::DIST_L1, 3, CV_8U);
    double d1 = 0;
    cv::minMaxLoc(l1, nullptr, &d1);
    for (const int k : {5, 7, 9, 31}) {
      const int expected = std::min(k, std::max(3, (int(0.4 * r) - 1) | 1));
      ASSERT_EQ(internal::ClosingKernelFor(raw, k), expected) << "shape " << i << " r " << r << " kernel " << k;
      const int hi = std::min(k, std::max(3, (int(0.4 * d1) - 1) | 1));
      const int lo = std::min(k, std::max(3, (int(0.4 * d1 / std::sqrt(2.0)) - 1) | 1));
      ++(hi == lo ? cheap : exact_needed);
    }
  }
  // Both paths are exercised.
  EXPECT_GT(cheap, 100);
  EXPECT_GT(exact_needed, 50);
}

}  // namespace
}  // namespace rgbdhand
