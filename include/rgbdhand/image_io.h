#pragma once

/// \file image_io.h  (target rgbdhand::io)
/// Reading and writing images with the checks RGB-D data needs, and atomic file writing.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>

#include <opencv2/core.hpp>

namespace rgbdhand {

/// Limits every image reader enforces before it decodes anything, so that a corrupt or hostile
/// header (a 100000 x 100000 PNG of a few bytes) is refused instead of allocating gigabytes.
/// They are far above any RGB-D camera (Kinect v2 colour is 2 Mpx, 8K video 33 Mpx).
inline constexpr int kMaxImageSide = 32768;                   ///< pixels, width or height
inline constexpr int64_t kMaxImagePixels = 100'000'000;      ///< width x height
inline constexpr int64_t kMaxImageFileBytes = 1LL << 30;     ///< 1 GiB
inline constexpr int64_t kMaxTextFileBytes = 1LL << 30;      ///< lists, manifests, YAML, JSON lines

/// What an image file's header says, read without decoding it.
struct ImageHeader {
  std::string format;  ///< "PNG", "JPEG", "PNM", "TIFF", "BMP"
  int64_t width = 0;
  int64_t height = 0;
};

/// Reads the size from the header of a PNG, JPEG, PNM (P1..P6), TIFF or BMP file in memory.
/// nullopt when the bytes are none of these (or the header is cut before the size).
std::optional<ImageHeader> SniffImageHeader(std::span<const uint8_t> bytes);

/// Decodes an image file held in memory, as stored (cv::IMREAD_UNCHANGED), after checking its header
/// against the limits above. `what` names the data in messages ("depth image d/0.png").
/// \throws IoError for an unsupported format, a size over the limits or undecodable data.
cv::Mat DecodeImage(std::span<const uint8_t> bytes, const std::string& what);

/// Reads an image file as stored (any type), with the checks of DecodeImage. \throws IoError.
cv::Mat ReadImage(const std::filesystem::path& path, const std::string& what = "image");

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

/// Reads a whole file. \throws IoError when it is missing, unreadable or larger than `max_bytes`
/// (checked before reading).
std::string ReadFileBytes(const std::filesystem::path& path, int64_t max_bytes, const std::string& what = "file");

/// Reads a whole text file. \throws IoError when it is missing, unreadable or over kMaxTextFileBytes.
std::string ReadTextFile(const std::filesystem::path& path);

}  // namespace rgbdhand
