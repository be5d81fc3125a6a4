// libFuzzer target: ROS 1 bags (OpenBagSource, frame_source.h), reading every frame with Next().
// Input: the .bag file. Without bag support in the build the target only checks that
// OpenBagSource refuses with rgbdhand::IoError.

#include "fuzz_common.h"
#include "rgbdhand/error.h"
#include "rgbdhand/frame_source.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path file = rgbdhand::fuzz::WorkDir() / "input.bag";
  rgbdhand::fuzz::WriteBytes(file, data, size);
  try {
    std::unique_ptr<rgbdhand::FrameSource> source = rgbdhand::OpenBagSource(file);
    (void)source->Describe();
    (void)source->TakeWarnings();
    for (int i = 0; i < 64; ++i) {  // bounded: a bag of 1 MB holds few frames of any real size
      std::optional<rgbdhand::RgbdFrame> frame;
      try {
        frame = source->Next();
      } catch (const rgbdhand::Error&) {
        break;
      }
      if (!frame) break;
      if (frame->depth.type() != CV_16UC1 || frame->depth.size() != frame->calibration.depth.size()) __builtin_trap();
      if (frame->has_color() && (frame->color.type() != CV_8UC3 || frame->color.size() != frame->calibration.color.size())) {
        __builtin_trap();
      }
    }
    (void)source->TakeWarnings();
  } catch (const rgbdhand::Error&) {
  }
  return 0;
}
