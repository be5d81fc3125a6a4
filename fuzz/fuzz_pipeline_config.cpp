// libFuzzer target: pipeline YAML (LoadPipelineConfig -> ApplyPipelineYaml; pipeline_config.h).
//
// Input: the YAML file, loaded over a default PipelineConfig. A config that loads must survive
// PipelineConfigToYaml and ApplyPipelineYaml again (the round trip must not throw) and print the
// same YAML the second time.

#include "fuzz_common.h"
#include "rgbdhand/error.h"
#include "rgbdhand/pipeline_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::filesystem::path file = rgbdhand::fuzz::WorkDir() / "pipeline.yml";
  rgbdhand::fuzz::WriteBytes(file, data, size);
  rgbdhand::PipelineConfig config;
  try {
    config = rgbdhand::LoadPipelineConfig(file);
  } catch (const rgbdhand::Error&) {
    return 0;
  }
  // Round trip: nothing is caught here, so a throw is reported.
  const std::string yaml = rgbdhand::PipelineConfigToYaml(config);
  rgbdhand::PipelineConfig again;
  rgbdhand::ApplyPipelineYaml(again, yaml, "round trip");
  if (rgbdhand::PipelineConfigToYaml(again) != yaml) __builtin_trap();
  return 0;
}
