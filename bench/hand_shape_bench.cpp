// Hand shape (issue 5): from a rough hand region to a described hand (clean-up, palm centre, wrist
// cut, contour, metric size), one core. Inputs: ground-truth hand masks of synthetic Kinect v2
// frames (512x424) with the forearm added back from the person mask, so the wrist cut has work.

#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/hand_shape.h"
#include "rgbdhand/segmentation.h"
#include "rgbdhand/synth.h"

namespace rgbdhand {
namespace {

struct Region {
  cv::Mat mask;
  cv::Rect box;
};

struct Scenes {
  std::vector<Region> regions;
  std::vector<RgbdFrame> frames;
};

/// Hand plus everything of its person within 0.14 m in 3D of the palm centre (a sphere region,
/// as the segmenter cuts it), from a few frames at 1..3 m.
const Scenes& BenchScenes() {
  static const Scenes scenes = [] {
    Scenes s;
    SynthParams params;
    params.frames = 60;
    const SynthSequence seq(params, PresetCalibration(CameraPreset::kKinectV2), 4);
    for (int i = 0; i < seq.size(); i += 6) {
      SynthFrame f = seq.Render(i);
      const CameraIntrinsics& k = f.frame.calibration.depth;
      for (const HandGroundTruth& h : f.ground_truth.hands) {
        const cv::Point3d c(h.palm_center_m[0], h.palm_center_m[1], h.palm_center_m[2]);
        cv::Mat mask(f.frame.depth.size(), CV_8UC1, cv::Scalar(0));
        for (int r = 0; r < mask.rows; ++r) {
          for (int col = 0; col < mask.cols; ++col) {
            const uint16_t d = f.frame.depth.at<uint16_t>(r, col);
            if (!d || f.person_mask.at<uint8_t>(r, col) != h.person_id) continue;
            const cv::Point3d p = BackProject(k, col, r, d * f.frame.depth_unit_m);
            if (cv::norm(p - c) < 0.14) mask.at<uint8_t>(r, col) = 255;
          }
        }
        const cv::Rect box = cv::boundingRect(mask);
        if (box.area() == 0) continue;
        s.regions.push_back({mask(box).clone(), box});
        s.frames.push_back(f.frame);
      }
    }
    return s;
  }();
  return scenes;
}

void BM_DescribeHand_KinectV2(benchmark::State& state) {
  const Scenes& s = BenchScenes();
  size_t i = 0;
  for (auto _ : state) {
    const RgbdFrame& f = s.frames[i];
    benchmark::DoNotOptimize(
        DescribeHand(s.regions[i].mask, s.regions[i].box, {f.depth, f.depth_unit_m, f.calibration.depth}));
    i = (i + 1) % s.regions.size();
  }
  state.SetItemsProcessed(state.iterations());  // items/s = hands/s
}
BENCHMARK(BM_DescribeHand_KinectV2)->Unit(benchmark::kMicrosecond);

// The same hands with the segmenter's shape parameters: the wrist where the mask narrows, the palm
// centre placed from the wrist (one more pass over the mask for the slab widths).
void BM_DescribeHand_KinectV2_WristNarrowing(benchmark::State& state) {
  const Scenes& s = BenchScenes();
  const HandShapeParams params = SegmentationParams{}.shape;
  size_t i = 0;
  for (auto _ : state) {
    const RgbdFrame& f = s.frames[i];
    benchmark::DoNotOptimize(
        DescribeHand(s.regions[i].mask, s.regions[i].box, {f.depth, f.depth_unit_m, f.calibration.depth}, params));
    i = (i + 1) % s.regions.size();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_DescribeHand_KinectV2_WristNarrowing)->Unit(benchmark::kMicrosecond);

void BM_CleanHandMask_KinectV2(benchmark::State& state) {
  const Scenes& s = BenchScenes();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(CleanHandMask(s.regions[i].mask));
    i = (i + 1) % s.regions.size();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_CleanHandMask_KinectV2)->Unit(benchmark::kMicrosecond);

void BM_PalmCenter(benchmark::State& state) {
  const Scenes& s = BenchScenes();
  const bool erosion = state.range(0) == 1;
  size_t i = 0;
  for (auto _ : state) {
    const cv::Mat& m = s.regions[i].mask;
    benchmark::DoNotOptimize(erosion ? PalmCenterByErosion(m) : PalmCenterByDistanceTransform(m, 0.9));
    i = (i + 1) % s.regions.size();
  }
}
BENCHMARK(BM_PalmCenter)->Arg(0)->Arg(1)->ArgName("erosion")->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace rgbdhand
