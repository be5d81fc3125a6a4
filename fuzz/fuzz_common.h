#pragma once

// Shared by the libFuzzer targets in fuzz/ and by make_seeds.cpp (issue 10).
//
// Every target feeds its input through the library's public, file-based entry points, so the
// bytes take the same path as a user's file. Each process gets one scratch folder in /dev/shm
// (RAM, so the per-input writes are cheap), created on first use and removed at exit.
//
// rgbdhand::Error (IoError, InvalidArgument) is the expected outcome of a bad input; the targets
// catch only that. Anything else escaping (std::exception, cv::Exception, YAML::Exception, ...)
// reaches libFuzzer as an uncaught exception and is reported as a finding.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include <unistd.h>

namespace rgbdhand::fuzz {

/// Separates the files packed into one input (see Split). Chosen so that it does not occur in the
/// text formats nor, in practice, in PNG data.
inline constexpr std::string_view kSeparator = "\n%%RGBDHAND-FILE%%\n";

/// The per-process scratch folder, /dev/shm/rgbdhand-fuzz-<pid>/ (or $TMPDIR when /dev/shm is
/// missing), created on first call and removed at exit.
inline const std::filesystem::path& WorkDir() {
  static const std::filesystem::path dir = [] {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::path base = fs::is_directory("/dev/shm", ec) ? fs::path("/dev/shm") : fs::temp_directory_path();
    fs::path d = base / ("rgbdhand-fuzz-" + std::to_string(::getpid()));
    fs::remove_all(d, ec);
    fs::create_directories(d);
    static fs::path to_remove = d;
    std::atexit([] {
      std::error_code e;
      std::filesystem::remove_all(to_remove, e);
    });
    return d;
  }();
  return dir;
}

/// Replaces `path` with exactly these bytes (creating the parent folders).
inline void WriteBytes(const std::filesystem::path& path, std::string_view bytes) {
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) {
    // Scratch space full or gone: not a finding in the code under test, so stop loudly.
    std::abort();
  }
}

inline void WriteBytes(const std::filesystem::path& path, const uint8_t* data, size_t size) {
  WriteBytes(path, std::string_view(reinterpret_cast<const char*>(data), size));
}

/// Removes a file or folder if it is there.
inline void Remove(const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::remove_all(path, ec);
}

/// Splits the input at kSeparator into at most `max_parts` parts (the last keeps any further
/// separators).
inline std::vector<std::string_view> Split(std::string_view input, size_t max_parts) {
  std::vector<std::string_view> parts;
  while (parts.size() + 1 < max_parts) {
    const size_t at = input.find(kSeparator);
    if (at == std::string_view::npos) break;
    parts.push_back(input.substr(0, at));
    input.remove_prefix(at + kSeparator.size());
  }
  parts.push_back(input);
  return parts;
}

/// The inverse of Split, for the seed writer.
inline std::string Join(const std::vector<std::string>& parts) {
  std::string out;
  for (size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) out += kSeparator;
    out += parts[i];
  }
  return out;
}

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace rgbdhand::fuzz
