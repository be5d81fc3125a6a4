// Skin detection on a 1920x1080 frame, one core. "pixels" = the per-pixel colour decision only
// (no noise reduction); "full" adds opening, closing and small-blob removal.

#include <memory>

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/skin.h"

namespace rgbdhand {
namespace {

// A coherent frame like a camera's: smooth colour gradients with sensor noise, and skin-toned
// ellipses (a face and two hands).
cv::Mat Frame() {
  cv::Mat f(1080, 1920, CV_8UC3);
  for (int r = 0; r < f.rows; ++r) {
    cv::Vec3b* p = f.ptr<cv::Vec3b>(r);
    for (int c = 0; c < f.cols; ++c) {
      p[c] = cv::Vec3b(uint8_t(60 + c * 120 / f.cols), uint8_t(80 + r * 100 / f.rows), uint8_t(90 + (c + r) * 60 / 3000));
    }
  }
  cv::ellipse(f, {960, 400}, {160, 210}, 0, 0, 360, cv::Scalar(120, 150, 205), -1);
  cv::ellipse(f, {500, 700}, {120, 160}, 30, 0, 360, cv::Scalar(110, 140, 200), -1);
  cv::ellipse(f, {1400, 700}, {120, 160}, -30, 0, 360, cv::Scalar(125, 160, 215), -1);
  cv::Mat jitter(f.size(), CV_8UC3);
  cv::RNG rng(5);
  rng.fill(jitter, cv::RNG::UNIFORM, 0, 8);  // sensor noise: +0..7 per channel
  cv::Mat out;
  cv::add(f, jitter, out);
  return out;
}

std::shared_ptr<const SkinModel> Model(SkinMethod method, bool context = true) {
  // Trained once on small synthetic images: the model's content does not change the look-up cost.
  std::vector<std::vector<SkinTrainingImage>> sets(1);
  for (int i = 0; i < 4; ++i) {
    SkinTrainingImage ex;
    ex.bgr = Frame()(cv::Rect(400 + 100 * i, 200, 320, 240)).clone();
    cv::resize(ex.bgr, ex.bgr, {160, 120});
    ex.mask = cv::Mat::zeros(ex.bgr.size(), CV_8UC1);
    cv::ellipse(ex.mask, {80, 60}, {40, 30}, 0, 0, 360, cv::Scalar(255), -1);
    sets[0].push_back(ex);
  }
  SkinTrainParams p;
  p.method = method;
  p.samples_per_set = 4000;
  p.trees = 40;
  p.context = context;
  return std::make_shared<const SkinModel>(TrainSkinModel(sets, p));
}

void Run(benchmark::State& state, SkinMethod method, bool full, bool context = true) {
  static const cv::Mat frame = Frame();
  SkinParams p;
  p.method = method;
  if (!full) p.post = SkinPostParams{.open_px = 0, .close_px = 0, .min_blob_fraction = 0.0};
  std::shared_ptr<const SkinModel> model;
  if (NeedsModel(method)) model = Model(method, context);
  const SkinDetector detector(p, model);
  const SkinSample sample{cv::Rect(930, 380, 60, 60)};
  const bool fixed_rule = method == SkinMethod::kHsv || method == SkinMethod::kFix || method == SkinMethod::kFixHue ||
                          method == SkinMethod::kHistogram;
  for (auto _ : state) {
    if (!full && fixed_rule) benchmark::DoNotOptimize(detector.ClassifyPixels(frame));
    else benchmark::DoNotOptimize(detector.Detect(frame, sample));
  }
  state.SetLabel(ToString(method) + (method == SkinMethod::kForest && !context ? " single stage" : "") +
                 (full ? " full" : " pixels") + ", 1920x1080");
}

void BM_SkinPixels(benchmark::State& state) { Run(state, AllSkinMethods()[size_t(state.range(0))], false); }
void BM_SkinFull(benchmark::State& state) { Run(state, AllSkinMethods()[size_t(state.range(0))], true); }

// Per-pixel methods (all but the forest, index 9) in AllSkinMethods() order.
BENCHMARK(BM_SkinPixels)->DenseRange(0, 8)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SkinFull)->DenseRange(0, 9)->Unit(benchmark::kMillisecond);
// The forest without its auto-context stage (models trained with --no-context).
void BM_SkinForestSingleStage(benchmark::State& state) { Run(state, SkinMethod::kForest, true, false); }
BENCHMARK(BM_SkinForestSingleStage)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rgbdhand
