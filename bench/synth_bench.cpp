// Synthetic RGB-D rendering (issue 3): one frame at 512x424 depth + 960x540 colour, one core.
// Target: >= 20 frames/s for the whole frame (scene, depth with noise, colour, masks, ground
// truth).

#include <benchmark/benchmark.h>

#include "rgbdhand/synth.h"

namespace rgbdhand {
namespace {

RgbdCalibration BenchCalibration() {
  RgbdCalibration c = PresetCalibration(CameraPreset::kKinectV2);
  c.color = ScaleIntrinsics(c.color, {960, 540});
  return c;
}

void RenderSequenceFrames(benchmark::State& state, int people, int hands,
                          ObjectMode objects = ObjectMode::kNone) {
  SynthParams params;
  params.frames = 1000;
  params.people = people;
  params.hands_per_person = hands;
  params.objects = objects;
  const SynthSequence seq(params, BenchCalibration(), 1);
  int i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(seq.Render(i));
    i = (i + 1) % params.frames;
  }
  state.SetItemsProcessed(state.iterations());  // items/s = frames/s
}

void BM_SynthFrame_OnePersonOneHand(benchmark::State& state) { RenderSequenceFrames(state, 1, 1); }
BENCHMARK(BM_SynthFrame_OnePersonOneHand)->Unit(benchmark::kMillisecond);

void BM_SynthFrame_TwoPeopleFourHands(benchmark::State& state) {
  RenderSequenceFrames(state, 2, 2);
}
BENCHMARK(BM_SynthFrame_TwoPeopleFourHands)->Unit(benchmark::kMillisecond);

// Issue 9: the right hand holds an object (placement against the hand, arm and body every frame).
void BM_SynthFrame_OnePersonHeldObject(benchmark::State& state) {
  RenderSequenceFrames(state, 1, 1, ObjectMode::kHeld);
}
BENCHMARK(BM_SynthFrame_OnePersonHeldObject)->Unit(benchmark::kMillisecond);

void BM_SynthFrame_TwoPeopleFourHandsHeldObjects(benchmark::State& state) {
  RenderSequenceFrames(state, 2, 2, ObjectMode::kHeld);
}
BENCHMARK(BM_SynthFrame_TwoPeopleFourHandsHeldObjects)->Unit(benchmark::kMillisecond);

// The placement alone: SceneAt with a held object (called twice per frame, depth and colour time).
void BM_SynthSceneAtHeldObject(benchmark::State& state) {
  SynthParams params;
  params.frames = 1000;
  params.objects = ObjectMode::kHeld;
  const SynthSequence seq(params, BenchCalibration(), 1);
  double t = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(seq.SceneAt(t));
    t += 1.0 / 30;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SynthSceneAtHeldObject)->Unit(benchmark::kMicrosecond);

void BM_SynthRasterizeColor960x540(benchmark::State& state) {
  SynthParams params;
  params.frames = 1;
  const RgbdCalibration cal = BenchCalibration();
  const SynthSequence seq(params, cal, 1);
  const Scene scene = TransformScene(seq.SceneAt(0.0), cal.depth_to_color);
  for (auto _ : state) benchmark::DoNotOptimize(RasterizeScene(scene, cal.color));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SynthRasterizeColor960x540)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rgbdhand
