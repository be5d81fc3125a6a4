#include "rgbdhand/error.h"

#include "internal/check.h"

#include <cmath>
#include <sstream>

namespace rgbdhand {

void ThrowIfInvalid(const std::vector<std::string>& problems, const std::string& where) {
  if (problems.empty()) return;
  std::string message = where + ": ";
  for (size_t i = 0; i < problems.size(); ++i) {
    if (i > 0) message += "; ";
    message += problems[i];
  }
  throw InvalidArgument(message);
}

namespace internal {

std::string TypeName(int type) { return cv::typeToString(type); }

void Range(std::vector<std::string>& out, const std::string& name, double v, double lo, double hi) {
  if (!(v >= lo && v <= hi)) {
    std::ostringstream ss;
    ss << name << " must be in [" << lo << ", " << hi << "] (got " << v << ")";
    out.push_back(ss.str());
  }
}

void Positive(std::vector<std::string>& out, const std::string& name, double v) {
  if (!(v > 0) || !std::isfinite(v)) {
    std::ostringstream ss;
    ss << name << " must be > 0 (got " << v << ")";
    out.push_back(ss.str());
  }
}

std::string SizeString(cv::Size size) {
  return std::to_string(size.width) + "x" + std::to_string(size.height);
}

void RequireType(const cv::Mat& mat, int type, const char* function, const char* argument) {
  if (mat.empty()) {
    throw InvalidArgument(std::string(function) + ": " + argument + " must be a non-empty " +
                          TypeName(type) + " image (got an empty image)");
  }
  if (mat.type() != type) {
    throw InvalidArgument(std::string(function) + ": " + argument + " must be " + TypeName(type) +
                          " (got " + TypeName(mat.type()) + ")");
  }
}

void RequireSize(const cv::Mat& mat, cv::Size size, const char* function, const char* argument,
                 const char* expected_from) {
  if (mat.size() != size) {
    throw InvalidArgument(std::string(function) + ": " + argument + " must be " + SizeString(size) +
                          " (" + expected_from + ") but is " + SizeString(mat.size()));
  }
}

}  // namespace internal
}  // namespace rgbdhand
