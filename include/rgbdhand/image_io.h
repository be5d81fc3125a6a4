#pragma once

/// \file image_io.h  (target rgbdhand::io)
/// Reading and writing images with the checks RGB-D data needs, and atomic file writing.

#include <filesystem>
#include <functional>
#include <string>

#include <opencv2/core.hpp>

namespace rgbdhand {

/// Reads a 16-bit single-channel depth image (PNG, TIFF, PGM). An 8-bit or multi-channel image is
/// refused with IoError naming the file and what it holds, never silently converted.
cv::Mat ReadDepthImage(const std::filesystem::path& path);

/// Reads an 8-bit colour image as CV_8UC3 BGR. Grey images are expanded to three channels and an
/// alpha channel is dropped; 16-bit colour is refused with IoError.
cv::Mat ReadColorImage(const std::filesystem::path& path);

/// Writes an image atomically (temporary name in the same folder, then rename). The format follows
/// the extension. A CV_16UC1 image must go to .png, .pgm or .tiff. \throws IoError.
void WriteImage(const std::filesystem::path& path, const cv::Mat& image);

/// Writes a file atomically: `writer` fills a temporary file beside `path`, which is renamed over
/// `path` only when `writer` returns; on any exception the temporary file is removed and the
/// exception passes on. \throws IoError when the folder cannot be written.
void WriteFileAtomically(const std::filesystem::path& path,
                         const std::function<void(const std::filesystem::path& tmp)>& writer);

/// A file written under a temporary name beside `path` and moved over `path` by Commit(); the
/// destructor removes the temporary file when Commit() was not reached. For outputs written over a
/// long time (a run's JSON lines, a video) that must never appear half-written under their name.
/// The temporary name keeps the extension, so writers that choose a format by extension still work.
class AtomicFile {
 public:
  /// \throws IoError when the folder does not exist or `path` is a folder.
  explicit AtomicFile(std::filesystem::path path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  const std::filesystem::path& path() const { return path_; }
  const std::filesystem::path& tmp() const { return tmp_; }
  /// Renames the temporary file over `path`. \throws IoError when the rename fails.
  void Commit();

 private:
  std::filesystem::path path_, tmp_;
  bool committed_ = false;
};

/// Reads a whole text file. \throws IoError when it is missing or unreadable.
std::string ReadTextFile(const std::filesystem::path& path);

}  // namespace rgbdhand
