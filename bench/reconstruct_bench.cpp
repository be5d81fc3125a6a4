// Object fusion (issue 9, part 3; docs/reconstruct.md): one frame of a turning 12 x 8 x 6 cm box at
// 0.8 m (Kinect v2 preset, noise on) aligned by ICP onto a model of 10 earlier frames and integrated
// into the TSDF, and the mesh extraction of that model. Open3D runs its OpenMP loops inside; the
// figures are for one process, with OpenCV on one core (main.cpp).

#include <vector>

#include <benchmark/benchmark.h>

#include "rgbdhand/camera.h"
#include "rgbdhand/reconstruct.h"
#include "rgbdhand/synth_geometry.h"
#include "rgbdhand/synth_render.h"

namespace rgbdhand {
namespace {

struct BoxFrame {
  cv::Mat depth, color, mask;
};

BoxFrame RenderTurningBox(const CameraIntrinsics& k, int frame) {
  const cv::Matx33d r = AxisAngle({1, 0, 0}, -0.61) * AxisAngle({0, 1, 0}, 0.44 + 0.105 * frame);
  Scene scene;
  scene.primitives.push_back(Primitive::Box({0.02, 0.01, 0.8}, r, {0.06, 0.04, 0.03}).WithAlbedo({0.2f, 0.5f, 0.8f}));
  scene.primitives.push_back(Primitive::Plane({0, 0, 1.6}, {0, 0, -1}));
  const RenderedView view = RasterizeScene(scene, k);
  return {MakeDepthImage(scene, view, k, 0.001, Kinect2Noise(), 7 + static_cast<uint64_t>(frame)),
          ShadeColor(scene, view, k), view.primitive == 0};
}

const std::vector<BoxFrame>& Frames() {
  static const std::vector<BoxFrame> frames = [] {
    std::vector<BoxFrame> f;
    const CameraIntrinsics k = PresetCalibration(CameraPreset::kKinectV2).depth;
    for (int i = 0; i < 12; ++i) f.push_back(RenderTurningBox(k, i));
    return f;
  }();
  return frames;
}

ObjectFusion ModelOfTenFrames() {
  ObjectFusion fusion(PresetCalibration(CameraPreset::kKinectV2).depth);
  for (int i = 0; i < 10; ++i) fusion.Integrate(Frames()[i].depth, 0.001, Frames()[i].color, Frames()[i].mask);
  return fusion;
}

void BM_ReconstructIntegrateFrame(benchmark::State& state) {
  const BoxFrame& next = Frames()[10];
  for (auto _ : state) {
    state.PauseTiming();
    ObjectFusion fusion = ModelOfTenFrames();
    state.ResumeTiming();
    benchmark::DoNotOptimize(fusion.Integrate(next.depth, 0.001, next.color, next.mask));
  }
}
BENCHMARK(BM_ReconstructIntegrateFrame)->Unit(benchmark::kMillisecond);

void BM_ReconstructExtractMesh(benchmark::State& state) {
  const ObjectFusion fusion = ModelOfTenFrames();
  for (auto _ : state) benchmark::DoNotOptimize(fusion.ExtractMesh());
}
BENCHMARK(BM_ReconstructExtractMesh)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rgbdhand
