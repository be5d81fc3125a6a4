// libFuzzer target: ground-truth JSON lines (GroundTruthFromJson, ground_truth_io.h).
// Input: one line of groundtruth.jsonl. What parses must survive GroundTruthToJson and parse again.

#include "fuzz_common.h"
#include "rgbdhand/error.h"
#include "rgbdhand/ground_truth_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string line(rgbdhand::fuzz::AsText(data, size));
  rgbdhand::FrameGroundTruth gt;
  try {
    gt = rgbdhand::GroundTruthFromJson(line);
  } catch (const rgbdhand::Error&) {
    return 0;
  }
  const rgbdhand::FrameGroundTruth again = rgbdhand::GroundTruthFromJson(rgbdhand::GroundTruthToJson(gt));
  if (again.hands.size() != gt.hands.size() || again.people.size() != gt.people.size()) __builtin_trap();
  return 0;
}
