#pragma once

/// \file pipeline_config.h  (target rgbdhand::io)
/// PipelineConfig as YAML. Every field of every stage has a key, named as in the C++ struct, nested
/// by stage: `segmentation.sphere.radius_m`, `tracking.params.max_coast_frames`. A file may give any
/// subset; the rest keep their defaults. Unknown keys are errors (a typo must not pass silently).
/// `rgbdhand run --print-config` prints PipelineConfigToYaml(PipelineConfig{}).

#include <filesystem>
#include <string>
#include <vector>

#include "rgbdhand/pipeline.h"

namespace rgbdhand {

/// The whole configuration, every key with its value, one comment line per section.
std::string PipelineConfigToYaml(const PipelineConfig& config);

/// Applies the keys of a YAML document to `config` (the keys it lacks keep their values).
/// \throws InvalidArgument naming `source` and the key: unknown key, wrong type, bad enum name,
///         or a value that fails Validate().
void ApplyPipelineYaml(PipelineConfig& config, const std::string& yaml, const std::string& source);

/// Reads a YAML file over the defaults. \throws IoError (missing, unreadable), InvalidArgument.
PipelineConfig LoadPipelineConfig(const std::filesystem::path& path);

/// Applies one `key=value` override (`segmentation.sphere.radius_m=0.12`; value in YAML syntax).
/// \throws InvalidArgument (malformed, unknown key, bad value).
void ApplyPipelineOverride(PipelineConfig& config, const std::string& assignment);

/// Every key, dotted, in order (for --help and tests).
std::vector<std::string> PipelineConfigKeys();

}  // namespace rgbdhand
