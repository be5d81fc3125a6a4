// Objects held in the hand (issue 9), one core: the object region next to one hand
// (SegmentHeldObject), its features (HOG of four channels, the colour frame's among them, + metric
// size and shape), the linear SVM's prediction, and all three together -- the budget is
// 1 ms per hand. Input: synthetic
// held-object frames (Kinect v2, noise on) at about 1.2, 2 and 2.8 m; the hands come from the
// default HandSegmenter.

#include <random>

#include <benchmark/benchmark.h>

#include "rgbdhand/objects.h"
#include "rgbdhand/pointing.h"
#include "rgbdhand/segmentation.h"
#include "rgbdhand/synth.h"

namespace rgbdhand {
namespace {

struct HeldFrame {
  RgbdFrame frame;
  HandObservation hand;
  bool ok = false;
};

/// The first frame of a held-object sequence whose first hand is at about `depth_m`.
HeldFrame MakeHeldFrame(double depth_m) {
  SynthParams sp;
  sp.frames = 40;
  sp.objects = ObjectMode::kHeld;
  sp.person_min_depth_m = depth_m;
  sp.person_max_depth_m = depth_m + 0.1;
  const SynthSequence seq(sp, PresetCalibration(CameraPreset::kKinectV2), 3);
  const HandSegmenter segmenter;
  HeldFrame out;
  for (int i = 0; i < seq.size() && !out.ok; i += 5) {
    SynthFrame f = seq.Render(i);
    const SegmentationResult r = segmenter.Segment(f.frame);
    for (const HandObservation& h : r.hands) {
      const ObjectContext ctx{.depth = f.frame.depth, .depth_unit_m = f.frame.depth_unit_m,
                              .intrinsics = f.frame.calibration.depth, .skin_at_depth = {}, .color_at_depth = {}};
      if (SegmentHeldObject(ctx, h)) {
        out.frame = f.frame;
        out.hand = h;
        out.ok = true;
        break;
      }
    }
  }
  return out;
}

const HeldFrame& Frame(int index) {
  static const HeldFrame frames[3] = {MakeHeldFrame(1.2), MakeHeldFrame(2.0), MakeHeldFrame(2.8)};
  return frames[index];
}

// With the colour frame, as the pipeline passes it (the colour-context channel reads it).
ObjectContext Ctx(const HeldFrame& f) {
  return {.depth = f.frame.depth, .depth_unit_m = f.frame.depth_unit_m, .intrinsics = f.frame.calibration.depth,
          .skin_at_depth = {}, .color_at_depth = {}, .color = PointingColorOf(f.frame)};
}

/// A model of the default feature length trained on random clusters (the weights' values do not
/// change the time).
const ObjectClassifier& Classifier() {
  static const ObjectClassifier clf = [] {
    const ObjectFeatureParams fp;
    std::mt19937 rng(1);
    std::normal_distribution<float> noise(0.f, 1.f);
    std::vector<std::vector<float>> x;
    std::vector<std::string> y;
    const std::vector<std::string> names = {"cup", "box", "mug", "book", "bottle", "bowl"};
    for (int i = 0; i < 60; ++i) {
      std::vector<float> v(static_cast<size_t>(fp.Length()));
      for (float& e : v) e = noise(rng);
      v[static_cast<size_t>(i % 6)] += 5;
      x.push_back(v);
      y.push_back(names[static_cast<size_t>(i % 6)]);
    }
    return ObjectClassifier(TrainObjectClassifier(x, y, fp, {}));
  }();
  return clf;
}

void BM_SegmentHeldObject(benchmark::State& state) {
  const HeldFrame& f = Frame(static_cast<int>(state.range(0)));
  if (!f.ok) {
    state.SkipWithError("no held object found");
    return;
  }
  const ObjectContext ctx = Ctx(f);
  int area = 0;
  for (auto _ : state) {
    const auto obj = SegmentHeldObject(ctx, f.hand);
    area = obj ? obj->area_px : 0;
    benchmark::DoNotOptimize(area);
  }
  state.counters["object_px"] = area;
  state.counters["hand_depth_m"] = f.hand.mean_depth_m;
}
BENCHMARK(BM_SegmentHeldObject)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

void BM_ObjectFeatures(benchmark::State& state) {
  const HeldFrame& f = Frame(static_cast<int>(state.range(0)));
  if (!f.ok) {
    state.SkipWithError("no held object found");
    return;
  }
  const ObjectContext ctx = Ctx(f);
  const DetectedObject obj = *SegmentHeldObject(ctx, f.hand);
  for (auto _ : state) benchmark::DoNotOptimize(ObjectFeatures(ctx, obj).data());
  state.counters["features"] = ObjectFeatureParams{}.Length();
}
BENCHMARK(BM_ObjectFeatures)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

void BM_ObjectPredict(benchmark::State& state) {
  const ObjectClassifier& clf = Classifier();
  const std::vector<float> x(static_cast<size_t>(ObjectFeatureParams{}.Length()), 0.5f);
  for (auto _ : state) benchmark::DoNotOptimize(clf.Predict(x).confidence);
}
BENCHMARK(BM_ObjectPredict)->Unit(benchmark::kMicrosecond);

// Segment + features + predict + centre refinement: what the pipeline's object stage adds per hand.
void BM_ObjectStagePerHand(benchmark::State& state) {
  const HeldFrame& f = Frame(static_cast<int>(state.range(0)));
  if (!f.ok) {
    state.SkipWithError("no held object found");
    return;
  }
  const ObjectContext ctx = Ctx(f);
  const ObjectClassifier& clf = Classifier();
  for (auto _ : state) {
    auto obj = SegmentHeldObject(ctx, f.hand);
    if (obj) clf.Classify(ctx, *obj);
    benchmark::DoNotOptimize(obj);
  }
}
BENCHMARK(BM_ObjectStagePerHand)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rgbdhand
