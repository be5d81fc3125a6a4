// Tracking (issue 8): HandTracker::Update with four hands per frame (two people, two hands each,
// waving), gestures and pointing targets attached, one core. Reported as time per frame.

#include <cmath>

#include <benchmark/benchmark.h>

#include "rgbdhand/tracking.h"

namespace rgbdhand {
namespace {

constexpr int64_t kFrameUs = 33333;

std::vector<TrackerDetection> Frame(int f, int hands) {
  std::vector<TrackerDetection> dets;
  const double t = f * kFrameUs * 1e-6;
  for (int i = 0; i < hands; ++i) {
    TrackerDetection d;
    const double w = 2 * CV_PI * t / (1.5 + 0.3 * i);
    d.position_m = {-0.6 + 0.4 * i + 0.1 * std::sin(w), 0.1 * std::cos(w), 1.5 + 0.1 * i};
    d.position_px = {100.0 + 80 * i, 200};
    d.person_id = 1 + i / 2;
    d.gesture = (f / 60 + i) % 2 ? "open" : "point";
    d.gesture_confidence = 0.8;
    d.finger_count = 5;
    if (d.gesture == "point") {
      PointingTarget p;
      p.origin_m = d.position_m;
      p.hit_m = cv::Point3d(0.5 * i, 0.3, 2.5);
      p.region_id = i;
      p.target = "surface";
      d.pointing = p;
    }
    dets.push_back(std::move(d));
  }
  return dets;
}

void BM_TrackerUpdate(benchmark::State& state) {
  const int hands = int(state.range(0));
  // A precomputed cycle of frames, so the loop times the tracker only.
  std::vector<std::vector<TrackerDetection>> frames;
  for (int f = 0; f < 600; ++f) frames.push_back(Frame(f, hands));
  HandTracker tracker;
  int f = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(tracker.Update(f, f * kFrameUs, frames[size_t(f) % frames.size()]));
    ++f;
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(std::to_string(hands) + " hands/frame");
}
BENCHMARK(BM_TrackerUpdate)->Arg(4)->Arg(1)->Arg(8)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rgbdhand
