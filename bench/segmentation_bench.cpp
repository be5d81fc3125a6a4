// Segmentation (issue 5): from a Kinect v2 depth frame (512x424, synthetic, noise on) to hand
// masks, contours and palm centres, one core. BM_SegmentFrame times the whole frame; its counters
// split it into the first pass over the full frame (planes, depth histogram, people growing) and
// the per-hand work, which is confined to each hand's region of interest (candidate, region,
// de-noising, palm centre, wrist cut, contour).

#include <benchmark/benchmark.h>

#include "rgbdhand/segmentation.h"
#include "rgbdhand/synth.h"

namespace rgbdhand {
namespace {

std::vector<RgbdFrame> BenchFrames(int hands, int people, bool full_colour = false) {
  SynthParams params;
  params.frames = 8;
  params.hands_per_person = hands;
  params.people = people;
  RgbdCalibration calib = PresetCalibration(CameraPreset::kKinectV2);
  if (!full_colour) calib.color = ScaleIntrinsics(calib.color, {240, 135});
  const SynthSequence seq(params, calib, 3);
  std::vector<RgbdFrame> frames;
  for (int i = 0; i < seq.size(); ++i) frames.push_back(seq.Render(i).frame);
  return frames;
}

void Run(benchmark::State& state, const std::vector<RgbdFrame>& frames, SegmentMethod method, bool tight = false,
         bool color_rim = true) {
  SegmentationParams p;
  p.method = method;
  p.tight_edges = tight;
  p.color_rim.enabled = color_rim;
  const HandSegmenter seg(p);
  size_t i = 0;
  double people_ms = 0, hands_ms = 0;
  int64_t hands = 0, n = 0;
  for (auto _ : state) {
    const SegmentationResult r = seg.Segment(frames[i++ % frames.size()]);
    benchmark::DoNotOptimize(r.hands.data());
    people_ms += r.timings.people_ms;
    hands_ms += r.timings.hands_ms;
    hands += int64_t(r.hands.size());
    ++n;
  }
  state.counters["first_pass_ms"] = people_ms / double(std::max<int64_t>(1, n));
  state.counters["ms_per_hand"] = hands_ms / double(std::max<int64_t>(1, hands));
  state.counters["hands_per_frame"] = double(hands) / double(std::max<int64_t>(1, n));
}

void BM_SegmentFrame_OnePersonOneHand(benchmark::State& state) {
  static const std::vector<RgbdFrame> frames = BenchFrames(1, 1);
  Run(state, frames, static_cast<SegmentMethod>(state.range(0)));
}
void BM_SegmentFrame_OnePersonTwoHands(benchmark::State& state) {
  static const std::vector<RgbdFrame> frames = BenchFrames(2, 1);
  Run(state, frames, static_cast<SegmentMethod>(state.range(0)));
}
void BM_SegmentFrame_TwoPeopleTwoHands(benchmark::State& state) {
  static const std::vector<RgbdFrame> frames = BenchFrames(2, 2);
  Run(state, frames, static_cast<SegmentMethod>(state.range(0)));
}

// The default method with --tight-edges (holes and flying pixels joined by their neighbours).
void BM_SegmentFrame_TightEdges_OnePersonTwoHands(benchmark::State& state) {
  static const std::vector<RgbdFrame> frames = BenchFrames(2, 1);
  Run(state, frames, SegmentMethod::kSphere, true);
}
BENCHMARK(BM_SegmentFrame_TightEdges_OnePersonTwoHands)->Unit(benchmark::kMillisecond);

// The default method on frames with the Kinect v2's full colour (1920x1080), where the silhouette's
// rim is decided by colour (SegmentationParams::color_rim; the frames above have 240x135 colour,
// too coarse for it): argument 1 = on (the default), 0 = off.
void BM_SegmentFrame_FullColour_OnePersonTwoHands(benchmark::State& state) {
  static const std::vector<RgbdFrame> frames = BenchFrames(2, 1, true);
  Run(state, frames, SegmentMethod::kSphere, false, state.range(0) != 0);
}
BENCHMARK(BM_SegmentFrame_FullColour_OnePersonTwoHands)->ArgName("color_rim")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void Methods(benchmark::internal::Benchmark* b) {
  for (int m = 0; m <= static_cast<int>(SegmentMethod::kSphereGrow); ++m) b->Arg(m);
  b->ArgName("method(0=band,1=rect,2=sphere,3=grow,4=sphere-grow)")->Unit(benchmark::kMillisecond);
}

BENCHMARK(BM_SegmentFrame_OnePersonOneHand)->Apply(Methods);
BENCHMARK(BM_SegmentFrame_OnePersonTwoHands)->Apply(Methods);
BENCHMARK(BM_SegmentFrame_TwoPeopleTwoHands)->Apply(Methods);

}  // namespace
}  // namespace rgbdhand
