// rgbdhand_digest: a hash of everything the pipeline returns on the benchmark's scenes, for checking
// that a change meant to be exact (a speed-up) leaves every result bit for bit as it was: build it
// before and after and compare the lines. Also a fixed workload for instruction counts:
//
//   rgbdhand_digest                      all three scenes, every 2nd frame of each sequence
//   valgrind --tool=callgrind --toggle-collect='rgbdhand::Pipeline::Process*'
//       rgbdhand_digest --scene 0 --step 10   (one command: the 40 frames BM_PipelineFrame/0 runs)
//
// Hashed per frame: person labels; per hand its mask, silhouette, box, palm centre (pixels and metres), palm
// radius, contour, track id, frame gesture and confidence, ray and plane hit; the plane; the events.
// One thread (as BM_PipelineFrame), FNV-1a over the bytes.

#include <tbb/global_control.h>

#include <CLI/CLI.hpp>

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "pipeline_scenes.h"
#include "rgbdhand/error.h"
#include "rgbdhand/pipeline.h"

namespace rgbdhand {
namespace {

class Digest {
 public:
  void Bytes(const void* p, size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) {
      h_ ^= b[i];
      h_ *= 1099511628211ull;
    }
  }
  void Add(double v) { Bytes(&v, sizeof v); }
  void Add(int64_t v) { Bytes(&v, sizeof v); }
  void Add(const std::string& s) {
    Add(static_cast<int64_t>(s.size()));
    Bytes(s.data(), s.size());
  }
  void Add(const cv::Point2d& p) {
    Add(p.x);
    Add(p.y);
  }
  void Add(const cv::Point3d& p) {
    Add(p.x);
    Add(p.y);
    Add(p.z);
  }
  void Add(const cv::Rect& r) {
    Add(int64_t{r.x});
    Add(int64_t{r.y});
    Add(int64_t{r.width});
    Add(int64_t{r.height});
  }
  void Add(const cv::Mat& m) {
    Add(int64_t{m.rows});
    Add(int64_t{m.cols});
    Add(int64_t{m.type()});
    for (int r = 0; r < m.rows; ++r) Bytes(m.ptr(r), m.cols * m.elemSize());
  }
  uint64_t value() const { return h_; }

 private:
  uint64_t h_ = 1469598103934665603ull;
};

void AddFrame(const FrameResult& r, Digest& d) {
  d.Add(r.person_labels);
  for (const HandResult& x : r.hands) {
    const HandObservation& h = x.hand;
    d.Add(h.mask);
    d.Add(h.Silhouette());
    d.Add(h.bbox_px);
    d.Add(h.palm_center_px);
    d.Add(h.palm_center_m);
    d.Add(h.palm_radius_px);
    for (const cv::Point& q : h.contour) d.Add(cv::Point2d(q));
    d.Add(int64_t{x.track_id});
    d.Add(x.frame_gesture);
    d.Add(x.frame_gesture_confidence);
    if (x.pointing) {
      d.Add(x.pointing->ray.origin_m);
      d.Add(cv::Point3d(x.pointing->ray.direction[0], x.pointing->ray.direction[1], x.pointing->ray.direction[2]));
      if (x.pointing->plane_hit_m) d.Add(*x.pointing->plane_hit_m);
    }
  }
  if (r.plane) {
    d.Add(cv::Point3d(r.plane->normal[0], r.plane->normal[1], r.plane->normal[2]));
    d.Add(r.plane->d);
    d.Add(int64_t{r.plane->inliers});
  }
  for (const TrackEvent& e : r.events) {
    d.Add(e.type);
    d.Add(int64_t{e.track_id});
    d.Add(int64_t{e.region_id});
  }
}

}  // namespace
}  // namespace rgbdhand

int main(int argc, char** argv) {
  using namespace rgbdhand;
  CLI::App app{"Hash of the pipeline's results on the benchmark scenes (bench/pipeline_scenes.h): the same "
               "line before and after a change means the same results, bit for bit."};
  int scene = -1, step = 2;
  app.add_option("--scene", scene, "Scene 0, 1 or 2 (BM_PipelineFrame/N); default all three")->check(CLI::Range(0, 2));
  app.add_option("--step", step, "Every STEP-th frame of each 100-frame sequence (10 = the benchmark's 40 frames)")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    Digest all;
    for (int s = 0; s < bench::kSceneCount; ++s) {
      if (scene >= 0 && s != scene) continue;
      Digest d;
      int frames = 0;
      size_t hands = 0;
      for (uint64_t seed = bench::kFirstSeed; seed < bench::kSeedEnd; ++seed) {
        const SynthSequence seq = bench::SceneSequence(s, seed);
        Pipeline pipeline{PipelineConfig{}};  // tracking starts afresh with each sequence
        for (int k = 0; k < seq.size(); k += step) {
          const RgbdFrame frame = seq.Render(k).frame;
          const FrameResult r = pipeline.Process(frame);
          AddFrame(r, d);
          ++frames;
          hands += r.hands.size();
        }
      }
      std::printf("scene %d %-24s frames %4d hands %5zu digest %016llx\n", s, bench::SceneName(s), frames, hands,
                  static_cast<unsigned long long>(d.value()));
      const uint64_t v = d.value();
      all.Bytes(&v, sizeof v);
    }
    if (scene < 0) std::printf("all scenes digest %016llx\n", static_cast<unsigned long long>(all.value()));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rgbdhand_digest: %s\n", e.what());
    return 1;
  }
  return 0;
}
