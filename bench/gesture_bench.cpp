// Gestures (issue 6), one core: the centre-distance curve, Lasso fingertips and FEMD against 100
// templates for one described hand; the features and prediction of each classifier. Input: designed
// hands (disc palm, rectangular fingers, wrist stub) at two sizes: a palm radius of 20 px (a hand at
// about 1 m on a Kinect v2) and 40 px (about 0.5 m).

#include <benchmark/benchmark.h>

#include "gesture_test_support.h"
#include "rgbdhand/gesture_classifier.h"
#include "rgbdhand/hand_features.h"

namespace rgbdhand {
namespace {

HandObservation BenchHand(double radius_px, int fingers) {
  test::DesignedHand d;
  const double k = radius_px / 40.0;
  d.size = cv::Size(static_cast<int>(320 * k) + 8, static_cast<int>(320 * k) + 8);
  d.center = cv::Point2d(160 * k + 4, 170 * k + 4);
  d.radius_px = radius_px;
  d.finger_width_px = 16 * k;
  d.finger_length_px = 95 * k;
  const std::vector<double> all = {165, 125, 95, 65, 30};
  d.finger_angles_deg.assign(all.begin(), all.begin() + fingers);
  return test::MakeDesignedHand(d);
}

std::vector<FemdSignature> Templates(double radius_px) {
  std::vector<FemdSignature> t;
  for (int i = 0; i < 100; ++i) {
    const CenterDistanceCurve c = ComputeCenterDistanceCurve(BenchHand(radius_px, i % 6));
    t.push_back(MakeFemdSignature(c, FindFingersLasso(c, {})));
  }
  return t;
}

// Curve + fingertips + FEMD against 100 templates: the issue's <= 0.5 ms budget.
void BM_CurveTipsFemd100(benchmark::State& state) {
  const double radius = double(state.range(0));
  const HandObservation hand = BenchHand(radius, 5);
  const std::vector<FemdSignature> templates = Templates(radius);
  const HandDepth depth;
  for (auto _ : state) {
    const CenterDistanceCurve curve = ComputeCenterDistanceCurve(hand);
    const std::vector<FingerSegment> fingers = FindFingersLasso(curve, {});
    const std::vector<Fingertip> tips = MakeFingertips(curve, fingers, hand, depth);
    const FemdSignature sig = MakeFemdSignature(curve, fingers);
    double best = 1e300;
    for (const FemdSignature& t : templates) best = std::min(best, Femd(sig, t));
    benchmark::DoNotOptimize(tips.data());
    benchmark::DoNotOptimize(best);
  }
  state.counters["contour_px"] = double(hand.contour.size());
}
BENCHMARK(BM_CurveTipsFemd100)->Arg(20)->Arg(40)->Unit(benchmark::kMicrosecond);

void BM_Curve(benchmark::State& state) {
  const HandObservation hand = BenchHand(double(state.range(0)), 5);
  for (auto _ : state) benchmark::DoNotOptimize(ComputeCenterDistanceCurve(hand).distance.data());
}
BENCHMARK(BM_Curve)->Arg(20)->Arg(40)->Unit(benchmark::kMicrosecond);

void BM_Femd(benchmark::State& state) {
  const std::vector<FemdSignature> t = Templates(20);
  for (auto _ : state) benchmark::DoNotOptimize(Femd(t[5], t[4]));
}
BENCHMARK(BM_Femd)->Unit(benchmark::kMicrosecond);

// Features + prediction of each classifier (trained on 60 designed hands of 0..5 fingers).
void BM_ClassifierPredict(benchmark::State& state) {
  GestureClassifierParams params;
  params.kind = static_cast<GestureClassifierKind>(state.range(0));
  std::vector<GestureFeatures> feats;
  std::vector<std::string> labels;
  for (int i = 0; i < 60; ++i) {
    GestureInput in;
    in.hand = BenchHand(18 + i % 5, i % 6);
    feats.push_back(ComputeGestureFeatures(in, params));
    labels.push_back(std::to_string(i % 6));
  }
  const GestureClassifier clf(TrainGestureClassifier(feats, labels, params));
  GestureInput in;
  in.hand = BenchHand(20, 3);
  for (auto _ : state) benchmark::DoNotOptimize(clf.Predict(in).label_index);
  state.SetLabel(ToString(params.kind));
}
BENCHMARK(BM_ClassifierPredict)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rgbdhand
