// The main job (issue 8): decoded Kinect v2 frames (depth 512x424, colour 1920x1080, noise on) of
// one person raising two hands, through the whole pipeline with the default configuration.
// Target: >= 300 frames/s end to end on one core; offline batches near-linear on two cores.
//
//   BM_PipelineFrame/<scene>   one frame, one thread (Analyze + Track), frames/s as items_per_second
//   BM_PipelineBatch/<threads> a 40-frame batch through the TBB pipeline `run` uses (Analyze in
//                              parallel, Track in order), frames/s for 1 and 2 threads
//   BM_PipelineStage/<stage>   the pipeline with every later stage switched off (where the time goes)
//   BM_DecodeRecordingFrame    reading one frame from PNG files (not part of the pipeline figures)

#include <tbb/global_control.h>
#include <tbb/parallel_pipeline.h>

#include <benchmark/benchmark.h>

#include <filesystem>

#include "rgbdhand/pipeline.h"
#include "rgbdhand/recording.h"
#include "pipeline_scenes.h"
#include "rgbdhand/synth.h"

namespace rgbdhand {
namespace {

/// 40 frames per scene, 10 from each of 4 sequences (seeds), since the cost depends on the scene (a
/// hand before the body costs more than one against the room): 0 = one person two hands, 1 = one
/// person two hands pointing, 2 = two people with two hands each.
const std::vector<RgbdFrame>& Frames(int scene) {
  static std::vector<RgbdFrame> cache[bench::kSceneCount];
  if (cache[scene].empty()) {
    for (uint64_t seed = bench::kFirstSeed; seed < bench::kSeedEnd; ++seed) {
      const SynthSequence seq = bench::SceneSequence(scene, seed);
      for (int i = 0; i < seq.size(); i += 10) cache[scene].push_back(seq.Render(i).frame);
    }
  }
  return cache[scene];
}

using bench::SceneName;

void BM_PipelineFrame(benchmark::State& state) {
  const int scene = static_cast<int>(state.range(0));
  const std::vector<RgbdFrame>& frames = Frames(scene);
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  Pipeline pipeline{PipelineConfig{}};
  size_t i = 0, hands = 0, n = 0;
  for (auto _ : state) {
    const FrameResult r = pipeline.Process(frames[i]);
    hands += r.hands.size();
    ++n;
    benchmark::DoNotOptimize(r.hands.data());
    i = (i + 1) % frames.size();
  }
  state.SetLabel(SceneName(scene));
  state.SetItemsProcessed(state.iterations());
  state.counters["hands_per_frame"] = n ? double(hands) / n : 0.0;
}
BENCHMARK(BM_PipelineFrame)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_PipelineBatch(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  const std::vector<RgbdFrame>& frames = Frames(0);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
  Pipeline pipeline{PipelineConfig{}};
  for (auto _ : state) {
    pipeline.Reset();
    size_t next = 0;
    tbb::parallel_pipeline(
        static_cast<size_t>(threads * 3),
        tbb::make_filter<void, size_t>(tbb::filter_mode::serial_in_order,
                                       [&](tbb::flow_control& fc) -> size_t {
                                         if (next == frames.size()) {
                                           fc.stop();
                                           return 0;
                                         }
                                         return next++;
                                       }) &
            tbb::make_filter<size_t, std::shared_ptr<FrameResult>>(
                tbb::filter_mode::parallel,
                [&](size_t i) { return std::make_shared<FrameResult>(pipeline.Analyze(frames[i])); }) &
            tbb::make_filter<std::shared_ptr<FrameResult>, void>(
                tbb::filter_mode::serial_in_order, [&](std::shared_ptr<FrameResult> r) { pipeline.Track(*r); }));
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * frames.size()));
  state.SetLabel(std::to_string(threads) + " thread" + (threads == 1 ? "" : "s"));
}
BENCHMARK(BM_PipelineBatch)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_PipelineStage(benchmark::State& state) {
  const int upto = static_cast<int>(state.range(0));  // 0 segmentation, 1 + features, 2 + classification, 3 + pointing, 4 + tracking
  const std::vector<RgbdFrame>& frames = Frames(1);
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  PipelineConfig c;
  c.features.enabled = upto >= 1;
  c.classification.enabled = upto >= 2;
  c.pointing.enabled = upto >= 3;
  c.tracking.enabled = upto >= 4;
  Pipeline pipeline{c};
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(pipeline.Process(frames[i]).hands.data());
    i = (i + 1) % frames.size();
  }
  static const char* names[] = {"segmentation", "+features", "+classification", "+pointing", "+tracking"};
  state.SetLabel(names[upto]);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PipelineStage)->DenseRange(0, 4)->Unit(benchmark::kMillisecond)->UseRealTime();

/// File decoding, measured apart from the pipeline: one frame of a recording in the project's format
/// (16-bit depth PNG 512x424 + colour PNG 1920x1080).
void BM_DecodeRecordingFrame(benchmark::State& state) {
  const std::vector<RgbdFrame>& frames = Frames(0);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "rgbdhand_bench_decode";
  std::filesystem::remove_all(dir);
  {
    RecordingWriter w(dir, frames[0].calibration);
    for (int i = 0; i < 8; ++i) w.Write(frames[static_cast<size_t>(i)]);
    w.Close();
  }
  const RecordingReader reader = RecordingReader::Open(dir);
  int i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(reader.Read(i).depth.data);
    i = (i + 1) % reader.size();
  }
  state.SetItemsProcessed(state.iterations());
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_DecodeRecordingFrame)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rgbdhand
