#pragma once

// Private helpers that build the library's contract-violation messages, so every message has the
// same shape: "Function: argument must be X (got Y)".

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace rgbdhand::internal {

/// "CV_16UC1", "CV_8UC3", ... for messages.
std::string TypeName(int type);

/// Throws InvalidArgument unless `mat` is non-empty and of `type`.
void RequireType(const cv::Mat& mat, int type, const char* function, const char* argument);

/// Throws InvalidArgument unless `mat` has exactly `size`.
void RequireSize(const cv::Mat& mat, cv::Size size, const char* function, const char* argument,
                 const char* expected_from);

/// Params validation: appends "name must be in [lo, hi] (got v)" when v is outside (or NaN).
void Range(std::vector<std::string>& out, const std::string& name, double v, double lo, double hi);
/// Appends "name must be > 0 (got v)" unless v is positive and finite.
void Positive(std::vector<std::string>& out, const std::string& name, double v);

/// "640x480"
std::string SizeString(cv::Size size);

}  // namespace rgbdhand::internal
