#pragma once

// OpenCV draws some of its random choices from the calling thread's cv::theRNG(): forests their
// bootstraps and variable subsets, SVM::trainAuto its fold split, GrabCut its k-means start. A
// result would then depend on what the thread did before (and, under TBB, on which thread ran it).
// ScopedTheRng starts the thread's generator from a known state for one call and hands the
// caller's state back afterwards, so the library never leaves a trace in the caller's stream.

#include <cstdint>

#include <opencv2/core.hpp>

namespace rgbdhand::internal {

class ScopedTheRng {
 public:
  /// Seed 1 gives the state of a fresh thread's generator (0xffffffff); other seeds differ from it.
  explicit ScopedTheRng(uint64_t seed) : ScopedTheRng(State{0xffffffffULL ^ (seed - 1)}) {}
  /// Starts the generator at `state` exactly.
  static ScopedTheRng WithState(uint64_t state) { return ScopedTheRng(State{state}); }
  ~ScopedTheRng() { cv::theRNG().state = saved_; }
  ScopedTheRng(const ScopedTheRng&) = delete;
  ScopedTheRng& operator=(const ScopedTheRng&) = delete;

 private:
  struct State {
    uint64_t value;
  };
  explicit ScopedTheRng(State state) : saved_(cv::theRNG().state) { cv::theRNG() = cv::RNG(state.value); }
  uint64_t saved_;
};

}  // namespace rgbdhand::internal
