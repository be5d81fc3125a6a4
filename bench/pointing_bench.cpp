// Pointing (issue 7): one pointing hand of a synthetic Kinect v2 frame (512x424, noise on) to a
// ray, per method, one core. Target: <= 0.2 ms per pointing hand.
//   BM_EstimatePointing/<m>  0 extremity, 1 histogram, 2 finger (depth only), 3 finger refined in the
//                            1920x1080 colour frame (PointingParams::color_refine)

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/hand_shape.h"
#include "rgbdhand/pointing.h"
#include "rgbdhand/synth.h"
#include "support/synthetic.h"

namespace rgbdhand {
namespace {

struct PointingScene {
  std::vector<HandObservation> hands;
  std::vector<RgbdFrame> frames;
};

const PointingScene& Scene() {
  static const PointingScene scene = [] {
    PointingScene s;
    SynthParams params;
    params.frames = 40;
    params.gestures = {Gesture::kPoint};
    const SynthSequence seq(params, PresetCalibration(CameraPreset::kKinectV2), 2);
    for (int i = 0; i < seq.size(); i += 4) {
      SynthFrame f = seq.Render(i);
      for (const HandGroundTruth& h : f.ground_truth.hands) {
        const auto hand = test::DescribeTruthHand(f, h.id);
        if (!hand) continue;
        s.hands.push_back(*hand);
        s.frames.push_back(f.frame);
      }
    }
    return s;
  }();
  return scene;
}

void BM_EstimatePointing(benchmark::State& state) {
  const PointingScene& s = Scene();
  const bool with_color = state.range(0) == 3;
  const PointingParams params{.method = with_color ? PointingMethod::kFingerLine
                                                   : static_cast<PointingMethod>(state.range(0))};
  state.SetLabel(ToString(params.method) + (with_color ? "+colour" : ""));
  size_t i = 0, refined = 0, n = 0;
  for (auto _ : state) {
    const RgbdFrame& f = s.frames[i];
    const PointingColor color = with_color ? PointingColor{f.color, f.calibration.color, f.calibration.depth_to_color}
                                           : PointingColor{};
    const PointingEstimate e = EstimatePointing(s.hands[i], f.depth, f.depth_unit_m, f.calibration.depth, params, color);
    refined += e.color_refined ? 1 : 0;
    ++n;
    benchmark::DoNotOptimize(e);
    i = (i + 1) % s.hands.size();
  }
  state.SetItemsProcessed(state.iterations());
  if (with_color) state.counters["colour_refined"] = n ? double(refined) / double(n) : 0.0;
}
BENCHMARK(BM_EstimatePointing)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);

void BM_FitDominantPlane(benchmark::State& state) {
  const RgbdFrame& f = Scene().frames[0];
  for (auto _ : state) {
    benchmark::DoNotOptimize(FitDominantPlane(f.depth, f.depth_unit_m, f.calibration.depth));
  }
}
BENCHMARK(BM_FitDominantPlane)->Unit(benchmark::kMillisecond);

void BM_MarchRay(benchmark::State& state) {
  const PointingScene& s = Scene();
  const RgbdFrame& f = s.frames[0];
  const PointingEstimate e = EstimatePointing(s.hands[0], f.depth, f.depth_unit_m, f.calibration.depth);
  for (auto _ : state) {
    benchmark::DoNotOptimize(MarchRay(e.origin_m, e.direction, f.depth, f.depth_unit_m, f.calibration.depth));
  }
}
BENCHMARK(BM_MarchRay)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rgbdhand
