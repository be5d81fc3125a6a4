#pragma once

// The pipeline benchmark's scenes (issue 8), shared by bench/pipeline_bench.cpp and the result
// digest (bench/digest.cpp): Kinect v2 frames (noise on) of synthetic people 1.2 to 2.5 m away
// raising two hands. 0 = one person, 1 = one person pointing, 2 = two people. Four sequences
// (seeds 21..24, plus 10 per scene) of 100 frames each.

#include <cstdint>

#include "rgbdhand/synth.h"

namespace rgbdhand::bench {

inline constexpr int kSceneCount = 3;
inline constexpr uint64_t kFirstSeed = 21, kSeedEnd = 25;

inline SynthParams SceneParams(int scene) {
  SynthParams p;
  p.frames = 100;
  p.hands_per_person = 2;
  p.people = scene == 2 ? 2 : 1;
  p.person_min_depth_m = 1.2;
  p.person_max_depth_m = 2.5;
  if (scene == 1) p.gestures = {Gesture::kPoint};
  return p;
}

inline SynthSequence SceneSequence(int scene, uint64_t seed) {
  return SynthSequence(SceneParams(scene), PresetCalibration(CameraPreset::kKinectV2), seed + 10 * uint64_t(scene));
}

inline const char* SceneName(int scene) {
  return scene == 0 ? "1person_2hands" : scene == 1 ? "1person_2hands_pointing" : "2people_4hands";
}

}  // namespace rgbdhand::bench
