// Skin detection: formulas on hand-computed pixels, the adaptive threshold, the dynamic ranges,
// metrics, ROI inputs and input immutability.

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/error.h"
#include "rgbdhand/skin.h"
#include "skin/skin_internal.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;

cv::Mat Pixels(std::initializer_list<cv::Vec3b> bgr) {
  cv::Mat m(1, int(bgr.size()), CV_8UC3);
  int i = 0;
  for (const cv::Vec3b& p : bgr) m.at<cv::Vec3b>(0, i++) = p;
  return m;
}

cv::Vec3b Rgb(uint8_t r, uint8_t g, uint8_t b) { return {b, g, r}; }

SkinParams NoPost(SkinMethod m) {
  SkinParams p;
  p.method = m;
  p.post = SkinPostParams{.open_px = 0, .close_px = 0, .min_blob_fraction = 0.0};
  return p;
}

TEST(SkinFormula, HsvThreeCases) {
  // R max: h = 60 (G - B) / d = 60 * 50 / 100 = 30 deg -> 1/12; S = 100/200; V = 200/255.
  cv::Vec3d v = SkinHsv(200, 150, 100);
  EXPECT_NEAR(v[0], 30.0 / 360.0, 1e-12);
  EXPECT_NEAR(v[1], 0.5, 1e-12);
  EXPECT_NEAR(v[2], 200.0 / 255.0, 1e-12);
  // R max, G < B: 60 * (50 - 100) / 150 = -20 deg -> +360 = 340 deg.
  EXPECT_NEAR(SkinHsv(200, 50, 100)[0], 340.0 / 360.0, 1e-12);
  // G max: 60 * (2 + (50 - 100) / 150) = 100 deg.
  EXPECT_NEAR(SkinHsv(100, 200, 50)[0], 100.0 / 360.0, 1e-12);
  // B max: 60 * (4 + (50 - 100) / 150) = 220 deg.
  EXPECT_NEAR(SkinHsv(50, 100, 200)[0], 220.0 / 360.0, 1e-12);
  // Grey: no hue, no saturation.
  EXPECT_EQ(SkinHsv(80, 80, 80)[0], 0.0);
  EXPECT_EQ(SkinHsv(80, 80, 80)[1], 0.0);
  EXPECT_EQ(SkinHsv(0, 0, 0)[1], 0.0);
}

TEST(SkinFormula, YcbcrConversion) {
  cv::Vec3d v = SkinYcbcr(0, 0, 0);
  EXPECT_DOUBLE_EQ(v[0], 16.0);
  EXPECT_DOUBLE_EQ(v[1], 128.0);
  EXPECT_DOUBLE_EQ(v[2], 128.0);
  v = SkinYcbcr(255, 0, 0);  // 16 + 65.738 * 255 / 256, 128 - 37.945 * 255 / 256, 128 + 112.439 * 255 / 256
  EXPECT_NEAR(v[0], 81.4812109375, 1e-9);
  EXPECT_NEAR(v[1], 90.20322265625, 1e-9);
  EXPECT_NEAR(v[2], 239.99978515625, 1e-9);
  v = SkinYcbcr(200, 150, 100);  // (13147.6 + 19358.55 + 2506) / 256 + 16 etc.
  EXPECT_NEAR(v[0], 152.7662109375, 1e-9);
  EXPECT_NEAR(v[1], 98.624609375, 1e-9);
  EXPECT_NEAR(v[2], 153.533984375, 1e-9);
}

TEST(SkinFormula, GreyErrorAndRotatedHue) {
  // I = (0.298936 * 200 + 0.587043 * 150 + 0.140209 * 100) / 255 = 0.634763; max(G, B) = 150 / 255.
  EXPECT_NEAR(GreyError(200, 150, 100), 0.0465277242412806, 1e-12);
  EXPECT_NEAR(GreyError(100, 100, 100), 0.010269858155266376, 1e-12);
  EXPECT_NEAR(GreyError(220, 150, 100), 0.06997368669569426, 1e-12);
  EXPECT_DOUBLE_EQ(RotatedHue(0.25), 0.75);
  EXPECT_DOUBLE_EQ(RotatedHue(0.75), 0.25);
  EXPECT_DOUBLE_EQ(RotatedHue(0.5), 0.0);
  EXPECT_DOUBLE_EQ(RotatedHue(0.0), 0.5);
}

TEST(SkinMethodNames, RoundTripAndUnknown) {
  for (SkinMethod m : AllSkinMethods()) EXPECT_EQ(SkinMethodFromString(ToString(m)), m);
  EXPECT_EQ(SkinMethodFromString("DistNormHue"), SkinMethod::kDistNormHue);
  EXPECT_EQ(AllSkinMethods().size(), 10u);
  try {
    SkinMethodFromString("skinny");
    FAIL() << "no throw";
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("unknown skin method 'skinny'"));
    EXPECT_THAT(e.what(), HasSubstr("maxminhue"));
  }
  EXPECT_TRUE(IsDynamic(SkinMethod::kMaxMin));
  EXPECT_FALSE(IsDynamic(SkinMethod::kFixHue));
  EXPECT_TRUE(NeedsModel(SkinMethod::kForest));
}

TEST(SkinDetectorFixed, HsvFixAndFixHueTablesMatchFormulas) {
  // hue 30 deg (skin), 340 deg, 100 deg, 220 deg, grey.
  const cv::Mat img = Pixels({Rgb(200, 150, 100), Rgb(200, 50, 100), Rgb(100, 200, 50), Rgb(50, 100, 200), Rgb(100, 100, 100)});
  const cv::Mat hsv = SkinDetector(NoPost(SkinMethod::kHsv)).ClassifyPixels(img);
  ASSERT_EQ(hsv.size(), img.size());
  const std::vector<uint8_t> expect_hsv = {255, 0, 0, 0, 0};
  for (int c = 0; c < 5; ++c) EXPECT_EQ(hsv.at<uint8_t>(0, c), expect_hsv[c]) << c;
  // fix: e = 0.0465 in [0.02511, 0.1177]; grey e = 0.0103 below; the others are negative.
  const cv::Mat fix = SkinDetector(NoPost(SkinMethod::kFix)).Detect(img).mask;
  const std::vector<uint8_t> expect_fix = {255, 0, 0, 0, 0};
  for (int c = 0; c < 5; ++c) EXPECT_EQ(fix.at<uint8_t>(0, c), expect_fix[c]) << c;
  // fixhue: newhue 0.583 (skin) and 340 deg -> 0.444 (below 0.47), 100 deg -> 0.778, 220 deg -> 0.111, grey 0 -> 0.5.
  const cv::Mat fh = SkinDetector(NoPost(SkinMethod::kFixHue)).Detect(img).mask;
  const std::vector<uint8_t> expect_fh = {255, 0, 0, 0, 255};
  for (int c = 0; c < 5; ++c) EXPECT_EQ(fh.at<uint8_t>(0, c), expect_fh[c]) << c;
  // A narrower hsv band that excludes 30 deg.
  SkinParams p = NoPost(SkinMethod::kHsv);
  p.hsv.hue_max = 0.08;
  EXPECT_EQ(SkinDetector(p).ClassifyPixels(img).at<uint8_t>(0, 0), 0);
  p.hsv.hue_max = 0.128;
  p.hsv.sat_max = 0.4;  // S = 0.5 is outside
  EXPECT_EQ(SkinDetector(p).ClassifyPixels(img).at<uint8_t>(0, 0), 0);
}

TEST(SkinAdaptiveThreshold, DesignedLikelihoodMap) {
  // Areas at 0.65 .. 0.05: 10, 30, 50, 55, 100, 200, 400. Changes: 20, 20, 5, 45, 100, 200:
  // the least change is between 0.45 and 0.35, so the lower threshold 0.35 is chosen.
  std::vector<float> values;
  auto add = [&values](int n, float v) { values.insert(values.end(), n, v); };
  add(10, 0.7f);
  add(20, 0.6f);
  add(20, 0.5f);
  add(5, 0.4f);
  add(45, 0.3f);
  add(100, 0.2f);
  add(200, 0.1f);
  add(100, 0.0f);
  const cv::Mat map = cv::Mat(values, true).reshape(1, 20);
  EXPECT_NEAR(AdaptiveLikelihoodThreshold(map, 0.65, 0.05, 0.1), 0.35, 1e-9);
  // Make the 0.25 -> 0.15 step the flattest instead: change the 0.2 band to 2 pixels.
  std::vector<float> v2(values.begin(), values.end());
  std::fill(v2.begin() + 100, v2.begin() + 200, 0.0f);
  std::fill(v2.begin() + 100, v2.begin() + 102, 0.2f);
  EXPECT_NEAR(AdaptiveLikelihoodThreshold(cv::Mat(v2, true).reshape(1, 20), 0.65, 0.05, 0.1), 0.15, 1e-9);
  EXPECT_THROW(AdaptiveLikelihoodThreshold(cv::Mat(), 0.65, 0.05, 0.1), InvalidArgument);
}

// The forest's per-image threshold: votes of a skin region (0.95), a wall rated half skin (0.6)
// and background (0.02). From 0.9 down to 0.5 the area first stays still (0.9 -> 0.85), so 0.85
// is chosen and the wall is left out; sure_skin and sure_background move out of its way. Off (0),
// the parameters come back unchanged.
TEST(SkinForestAdaptive, ThresholdRisesAboveAWallOfMiddleVotes) {
  cv::Mat votes(40, 50, CV_32F, cv::Scalar(0.02f));
  votes(cv::Rect(0, 0, 50, 16)).setTo(0.6f);    // the wall: 40 %
  votes(cv::Rect(10, 20, 20, 20)).setTo(0.95f);  // the skin: 20 %
  ForestSkinParams p;
  p.adaptive_max = 0.9;
  ASSERT_TRUE(p.Validate().empty());
  const ForestSkinParams q = internal::ForestParamsForImage(votes, p);
  EXPECT_NEAR(q.threshold, 0.85, 1e-9);
  EXPECT_GT(q.sure_skin, q.threshold);
  EXPECT_LT(q.sure_background, q.threshold);
  EXPECT_TRUE(q.Validate().empty());
  EXPECT_EQ(cv::countNonZero(votes >= float(q.threshold)), 400);
  EXPECT_EQ(cv::countNonZero(votes >= float(p.threshold)), 400 + 800);
  // All votes high (a close-up of skin): the threshold goes up to sure_skin's default, which moves.
  const ForestSkinParams all = internal::ForestParamsForImage(cv::Mat(8, 8, CV_32F, cv::Scalar(0.97f)), p);
  EXPECT_NEAR(all.threshold, 0.85, 1e-9);
  EXPECT_TRUE(all.Validate().empty());
  p.adaptive_max = 0;
  const ForestSkinParams off = internal::ForestParamsForImage(votes, p);
  EXPECT_EQ(off.threshold, p.threshold);
  EXPECT_EQ(off.sure_skin, p.sure_skin);
  EXPECT_EQ(off.sure_background, p.sure_background);
  for (double bad : {0.4, 0.5, 1.0, -0.1}) {
    p.adaptive_max = bad;
    EXPECT_FALSE(p.Validate().empty()) << bad;
  }
}

// The auto-context stage's cues on a designed probability map (100 x 50, so the box kernels are 3, 5
// and 13 px and the offsets 6 px): a certain skin square of 400 px with chroma (0.4, 0.4), a face
// sample of 100 px at 0.7, the rest 0 with chroma (0.6, 0.6).
TEST(SkinContext, CuesOfADesignedProbabilityMap) {
  const int rows = 50, cols = 100;
  cv::Mat prob(rows, cols, CV_32F, cv::Scalar(0.f));
  const cv::Rect square(20, 10, 20, 20), face(60, 20, 10, 10);
  prob(square).setTo(1.f);
  prob(face).setTo(0.7f);
  cv::Mat features(rows * cols, internal::kForestFeatureCount, CV_32F);
  for (int i = 0; i < features.rows; ++i) {
    for (int f = 0; f < features.cols; ++f) features.at<float>(i, f) = float(f) + 0.001f * float(i % 7);
    const bool in_square = square.contains(cv::Point(i % cols, i / cols));
    features.at<float>(i, 3) = features.at<float>(i, 4) = in_square ? 0.4f : 0.6f;
  }
  const cv::Mat x = internal::ContextFeatures(features, prob, face);
  ASSERT_EQ(x.rows, rows * cols);
  ASSERT_EQ(x.cols, internal::kContextFeatureCount);
  auto at = [&](int r, int c, int k) { return x.at<float>(r * cols + c, internal::kForestFeatureCount + k); };
  // The first stage's features come first, unchanged.
  EXPECT_EQ(cv::norm(x.colRange(0, internal::kForestFeatureCount), features, cv::NORM_INF), 0.0);
  EXPECT_FLOAT_EQ(at(20, 30, 0), 1.f);
  EXPECT_FLOAT_EQ(at(0, 0, 0), 0.f);
  EXPECT_FLOAT_EQ(at(20, 30, 1), 1.f);         // 3 x 3 mean inside the square
  EXPECT_NEAR(at(20, 40, 1), 1.f / 3, 1e-6);   // one of its three columns is in the square
  EXPECT_NEAR(at(20, 46, 5), 1.f / 3, 1e-6);   // the same mean, 6 px to the left
  EXPECT_NEAR(at(20, 34, 6), 1.f / 3, 1e-6);   // ... and 6 px to the right
  EXPECT_NEAR(at(20, 30, 4), 0.f, 1e-6);       // no spread inside the square
  EXPECT_GT(at(20, 40, 4), 0.4f);              // at its edge
  EXPECT_FLOAT_EQ(at(20, 41, 9), 1.f);         // 5 x 5 maximum reaches 2 px out
  EXPECT_FLOAT_EQ(at(20, 42, 9), 0.f);
  EXPECT_NEAR(at(20, 30, 10), 0.0, 1e-3);      // on the confident skin's chroma
  EXPECT_NEAR(at(0, 0, 10), 800.0, 1.0);       // 0.2 away in Cb and Cr, variance 1e-4
  EXPECT_NEAR(at(0, 0, 11), 0.0, 1e-3);        // the confident background's chroma
  EXPECT_NEAR(at(20, 30, 11), 800.0, 1.0);
  EXPECT_NEAR(at(20, 30, 12), 0.7, 1e-6);      // P at the face
  EXPECT_NEAR(at(20, 30, 13), 0.3, 1e-6);
  // Without a face the reference is the mean P over P >= 0.5.
  const cv::Mat y = internal::ContextFeatures(features, prob, cv::Rect());
  EXPECT_NEAR(y.at<float>(0, internal::kForestFeatureCount + 12), (400 * 1.0 + 100 * 0.7) / 500, 1e-6);
}

TEST(SkinYcbcr, DetectsGaussianCentreAndReportsThreshold) {
  // Skin-like pixels near the Gaussian's mean on the left, saturated blue on the right.
  cv::Mat img(40, 40, CV_8UC3, cv::Scalar(255, 0, 0));
  img(cv::Rect(0, 0, 20, 40)).setTo(cv::Scalar(120, 150, 210));
  const SkinResult r = SkinDetector(NoPost(SkinMethod::kYcbcr)).Detect(img);
  EXPECT_EQ(cv::countNonZero(r.mask(cv::Rect(0, 0, 20, 40))), 800);
  EXPECT_EQ(cv::countNonZero(r.mask(cv::Rect(20, 0, 20, 40))), 0);
  EXPECT_GE(r.threshold_low, 0.05 - 1e-9);
  EXPECT_LE(r.threshold_low, 0.65 + 1e-9);
}

TEST(SkinDynamic, DistNormAndMaxMinRangesFromSample) {
  // Sample: two pixels e = 0.046528 and two e = 0.069974; mu = 0.058251, sigma (n - 1) = 0.013537.
  cv::Mat img(4, 8, CV_8UC3, cv::Scalar(255, 0, 0));
  img(cv::Rect(0, 0, 1, 2)).setTo(cv::Scalar(100, 150, 200));
  img(cv::Rect(1, 0, 1, 2)).setTo(cv::Scalar(100, 150, 220));
  img(cv::Rect(4, 0, 4, 4)).setTo(cv::Scalar(100, 100, 100));  // e = 0.0103: outside every range here
  SkinParams p = NoPost(SkinMethod::kDistNorm);
  p.grey.min_sample_px = 4;
  p.grey.w1 = 1.0;
  p.grey.w2 = 2.0;
  const SkinSample sample{cv::Rect(0, 0, 2, 2)};
  SkinResult r = SkinDetector(p).Detect(img, sample);
  EXPECT_NEAR(r.threshold_low, 0.04471417273402184, 1e-9);
  EXPECT_NEAR(r.threshold_high, 0.08532377093741861, 1e-9);
  EXPECT_EQ(cv::countNonZero(r.mask(cv::Rect(0, 0, 2, 2))), 4);
  EXPECT_EQ(cv::countNonZero(r.mask(cv::Rect(4, 0, 4, 4))), 0);
  // w1 = 1: the lower bound mu - sigma = 0.0447 excludes nothing of the sample; with w1 = 0.1 the
  // e = 0.0465 pixels fall below mu - 0.1 sigma = 0.0569.
  r = SkinDetector(p).WithWeights(0.1, 2.0).Detect(img, sample);
  EXPECT_EQ(r.mask.at<uint8_t>(0, 0), 0);
  EXPECT_EQ(r.mask.at<uint8_t>(0, 1), 255);
  // maxmin with w1 = w2 = 1: [min e, max e].
  p.method = SkinMethod::kMaxMin;
  p.grey.w2 = 1.0;
  r = SkinDetector(p).Detect(img, sample);
  EXPECT_NEAR(r.threshold_low, 0.0465277242412806, 1e-12);
  EXPECT_NEAR(r.threshold_high, 0.06997368669569426, 1e-12);
  EXPECT_EQ(cv::countNonZero(r.mask(cv::Rect(0, 0, 2, 2))), 4);
  // maxminhue: hue of the sample is 30 deg and 25.7 deg.
  p.method = SkinMethod::kMaxMinHue;
  r = SkinDetector(p).Detect(img, sample);
  EXPECT_NEAR(r.threshold_low, RotatedHue(SkinHsv(220, 150, 100)[0]), 1e-12);
  EXPECT_NEAR(r.threshold_high, RotatedHue(SkinHsv(200, 150, 100)[0]), 1e-12);
}

TEST(SkinDynamic, NoSampleFailsClearly) {
  const cv::Mat img(30, 30, CV_8UC3, cv::Scalar(40, 90, 30));
  for (SkinMethod m : {SkinMethod::kDistNorm, SkinMethod::kMaxMin, SkinMethod::kDistNormHue, SkinMethod::kMaxMinHue}) {
    SkinParams p;
    p.method = m;
    const SkinDetector d(p);
    try {
      d.Detect(img);
      FAIL() << ToString(m);
    } catch (const InvalidArgument& e) {
      EXPECT_THAT(e.what(), HasSubstr("needs a skin sample"));
      EXPECT_THAT(e.what(), HasSubstr("no face"));
    }
    EXPECT_THROW(d.Detect(img, SkinSample{cv::Rect(25, 25, 10, 10)}), InvalidArgument);  // outside
    EXPECT_THROW(d.Detect(img, SkinSample{cv::Rect(0, 0, 2, 2)}), InvalidArgument);      // too small
  }
}

TEST(SkinDetectorContract, RejectsBadInputAndParams) {
  EXPECT_THROW(SkinDetector(NoPost(SkinMethod::kHsv)).Detect(cv::Mat(4, 4, CV_8UC1, cv::Scalar(0))), InvalidArgument);
  EXPECT_THROW(SkinDetector(NoPost(SkinMethod::kHsv)).Detect(cv::Mat()), InvalidArgument);
  SkinParams p;
  p.hsv.hue_min = 0.5;
  p.hsv.hue_max = 0.1;
  EXPECT_THROW(SkinDetector{p}, InvalidArgument);
  p = SkinParams{};
  p.post.open_px = 4;
  EXPECT_THROW(SkinDetector{p}, InvalidArgument);
  p = SkinParams{};
  p.method = SkinMethod::kHistogram;
  EXPECT_THROW(SkinDetector{p}, InvalidArgument);  // no model
  EXPECT_THROW(SkinDetector(NoPost(SkinMethod::kMaxMin)).ClassifyPixels(cv::Mat(2, 2, CV_8UC3)), InvalidArgument);
}

TEST(SkinDetectorRoi, RoiViewGivesSameMaskAsCopyAndInputIsUntouched) {
  cv::Mat big(60, 80, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(big, cv::RNG::UNIFORM, 0, 256);
  cv::circle(big, {40, 30}, 15, cv::Scalar(110, 140, 200), -1);
  const cv::Mat before = big.clone();
  const cv::Rect roi(13, 7, 50, 41);
  const cv::Mat view = big(roi);
  ASSERT_FALSE(view.isContinuous());
  for (SkinMethod m : {SkinMethod::kHsv, SkinMethod::kYcbcr, SkinMethod::kFix, SkinMethod::kFixHue, SkinMethod::kMaxMin}) {
    SkinParams p;
    p.method = m;
    const SkinDetector d(p);
    const SkinSample s{cv::Rect(22, 18, 8, 8)};
    const cv::Mat a = d.Detect(view, s).mask;
    const cv::Mat b = d.Detect(view.clone(), s).mask;
    ASSERT_EQ(a.size(), roi.size());
    EXPECT_EQ(cv::countNonZero(a != b), 0) << ToString(m);
    EXPECT_GT(cv::countNonZero(a), 0) << ToString(m);
  }
  EXPECT_EQ(cv::norm(big, before, cv::NORM_INF), 0.0);
}

TEST(SkinPost, RemovesSmallBlobsAndSpecks) {
  cv::Mat img(100, 100, CV_8UC3, cv::Scalar(255, 0, 0));
  img(cv::Rect(10, 10, 40, 40)).setTo(cv::Scalar(100, 150, 200));  // skin square
  img.at<cv::Vec3b>(80, 80) = cv::Vec3b(100, 150, 200);               // a single skin speck
  SkinParams p;
  p.method = SkinMethod::kFix;
  const cv::Mat m = SkinDetector(p).Detect(img).mask;
  EXPECT_EQ(m.at<uint8_t>(80, 80), 0);
  EXPECT_EQ(m.at<uint8_t>(30, 30), 255);
  EXPECT_EQ(SkinDetector(NoPost(SkinMethod::kFix)).Detect(img).mask.at<uint8_t>(80, 80), 255);
}

TEST(SkinMetrics, HandCountedConfusion) {
  // 3x3: truth skin at 5 pixels, prediction at 4; overlap 3.
  const cv::Mat truth = (cv::Mat_<uint8_t>(3, 3) << 255, 255, 255, 200, 128, 0, 0, 0, 0);
  const cv::Mat pred = (cv::Mat_<uint8_t>(3, 3) << 255, 255, 255, 0, 0, 255, 0, 0, 127);
  const SkinConfusion c = CompareSkinMasks(pred, truth);
  EXPECT_EQ(c.tp, 3);
  EXPECT_EQ(c.fp, 1);
  EXPECT_EQ(c.fn, 2);
  EXPECT_EQ(c.tn, 3);
  EXPECT_DOUBLE_EQ(c.Precision(), 0.75);
  EXPECT_DOUBLE_EQ(c.Recall(), 0.6);
  EXPECT_DOUBLE_EQ(c.Specificity(), 0.75);
  EXPECT_DOUBLE_EQ(c.Npv(), 0.6);
  EXPECT_DOUBLE_EQ(c.Accuracy(), 6.0 / 9.0);
  EXPECT_DOUBLE_EQ(c.F1(), 6.0 / 9.0);
  SkinConfusion sum = c;
  sum += c;
  EXPECT_EQ(sum.tp, 6);
  EXPECT_DOUBLE_EQ(sum.F1(), 6.0 / 9.0);
  const SkinConfusion none = CompareSkinMasks(cv::Mat::zeros(2, 2, CV_8UC1), cv::Mat::zeros(2, 2, CV_8UC1));
  EXPECT_DOUBLE_EQ(none.F1(), 1.0);
  EXPECT_DOUBLE_EQ(none.Precision(), 0.0);
  EXPECT_THROW(CompareSkinMasks(pred, cv::Mat::zeros(2, 3, CV_8UC1)), InvalidArgument);
}

TEST(SkinFace, NosePatchIsCentralBelowTheEyes) {
  const cv::Rect n = NosePatch(cv::Rect(100, 200, 80, 80), 0.25);
  EXPECT_EQ(n, cv::Rect(130, 234, 20, 20));
}

}  // namespace
}  // namespace rgbdhand
