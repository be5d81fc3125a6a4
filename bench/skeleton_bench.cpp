// Skeletons (issue 11), one core: SkeletonEstimator::Estimate on a synthetic frame (Kinect v2, noise
// on) with 1 or 2 people, segmented once in setup by the default HandSegmenter -- the budget
// is 2 ms per person. BM_SkeletonEstimateDepthHaar adds the Haar upper-body cascade on the depth
// rendering (skipped without opencv-data).

#include <benchmark/benchmark.h>

#include "rgbdhand/error.h"
#include "rgbdhand/segmentation.h"
#include "rgbdhand/skeleton.h"
#include "rgbdhand/skeleton_io.h"
#include "rgbdhand/synth.h"

namespace rgbdhand {
namespace {

struct SegmentedFrame {
  RgbdFrame frame;
  SegmentationResult seg;
};

SegmentedFrame MakeFrame(int people) {
  SynthParams sp;
  sp.frames = 1;
  sp.people = people;
  sp.hands_per_person = people == 1 ? 1 : 2;
  sp.person_min_depth_m = 1.8;
  sp.person_max_depth_m = 2.6;
  const SynthSequence seq(sp, PresetCalibration(CameraPreset::kKinectV2), 21);
  SegmentedFrame out;
  out.frame = seq.Render(0).frame;
  out.seg = HandSegmenter().Segment(out.frame);
  return out;
}

const SegmentedFrame& Frame(int people) {
  static const SegmentedFrame frames[2] = {MakeFrame(1), MakeFrame(2)};
  return frames[people - 1];
}

void Run(benchmark::State& state, const SkeletonEstimator& est) {
  const SegmentedFrame& f = Frame(static_cast<int>(state.range(0)));
  size_t n = 0;
  for (auto _ : state) {
    const SkeletonResult r = est.Estimate(f.frame, f.seg);
    n = r.skeletons.size();
    benchmark::DoNotOptimize(r.skeletons.data());
  }
  state.counters["people"] = static_cast<double>(n);
  // Skeletons per second of CPU time; 1000 / this = ms per person.
  state.counters["people_per_s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_SkeletonEstimate(benchmark::State& state) { Run(state, SkeletonEstimator()); }
BENCHMARK(BM_SkeletonEstimate)->DenseRange(1, 2)->Unit(benchmark::kMicrosecond);

void BM_SkeletonEstimateDepthHaar(benchmark::State& state) {
  std::shared_ptr<UpperBodyDetector> det;
  try {
    det = LoadHaarUpperBodyDetector();
  } catch (const IoError& e) {
    state.SkipWithError(e.what());
    return;
  }
  Run(state, SkeletonEstimator(SkeletonParams{.upper_body = UpperBodySource::kDepth}, det));
}
BENCHMARK(BM_SkeletonEstimateDepthHaar)->DenseRange(1, 2)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rgbdhand
