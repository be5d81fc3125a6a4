#pragma once

// Private to rgbdhand_io: the checks every YAML or JSON file goes through before a parser sees it
// (issue 10; docs/reliability.md). Fuzzing found endless loops in both YAML parsers that Debian 12
// ships: cv::FileStorage (OpenCV 4.6) loops on some malformed YAML and on base64 blocks, and
// yaml-cpp 0.7 loops on some invalid UTF-8. Neither can be interrupted, so text is checked first:
//  - for yaml-cpp (the pipeline configuration): valid UTF-8, no control characters, bounded nesting;
//  - for cv::FileStorage (calibrations, skin and gesture models): the same, no base64 blocks, and the
//    YAML must keep to the shapes cv::FileStorage itself writes (OpenCvYamlProblem), JSON must parse
//    with nlohmann-json.

#include <string>
#include <string_view>

namespace rgbdhand::internal {

/// Flow collections ([ ], { }) nested deeper than this are refused before any parser recurses.
inline constexpr int kMaxYamlNesting = 64;

/// Empty when `text` is valid UTF-8 without control characters other than tab, CR and LF, and no
/// flow collection nests deeper than kMaxYamlNesting; otherwise what is wrong and on which line.
std::string TextProblem(std::string_view text);

/// Empty when `text` keeps to the YAML that cv::FileStorage writes: "%YAML:1.0" and "---" lines,
/// comments, "key: value" lines and "- item" lines with consistent indentation, values that are
/// plain scalars, quoted strings on one line, "!!tag" lines or flow collections (which may continue
/// over several lines). Multi-line plain scalars, block scalars (| >), anchors and aliases are refused.
std::string OpenCvYamlProblem(std::string_view text);

/// Empty when `text` may be handed to cv::FileStorage (YAML or JSON); otherwise what is wrong.
std::string FileStorageTextProblem(std::string_view text);

}  // namespace rgbdhand::internal
