#include <algorithm>
#include <cctype>
#include <cstring>
#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"

namespace rgbdhand {

namespace fs = std::filesystem;

namespace {

std::string LowerExtension(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

uint32_t Be16(const uint8_t* p) { return (uint32_t{p[0]} << 8) | p[1]; }
uint32_t Be32(const uint8_t* p) { return (Be16(p) << 16) | Be16(p + 2); }
uint32_t Le16(const uint8_t* p) { return (uint32_t{p[1]} << 8) | p[0]; }
uint32_t Le32(const uint8_t* p) { return (Le16(p + 2) << 16) | Le16(p); }

std::optional<ImageHeader> SniffPng(std::span<const uint8_t> b) {
  // Signature, then the IHDR chunk: length(4) "IHDR" width(4) height(4), big-endian.
  if (b.size() < 24 || std::memcmp(b.data() + 12, "IHDR", 4) != 0) return std::nullopt;
  return ImageHeader{"PNG", Be32(b.data() + 16), Be32(b.data() + 20)};
}

std::optional<ImageHeader> SniffJpeg(std::span<const uint8_t> b) {
  // Walk the marker segments to the first start-of-frame (SOF0..SOF15 except DHT, JPG, DAC).
  size_t i = 2;
  while (i + 4 <= b.size()) {
    if (b[i] != 0xFF) return std::nullopt;
    const uint8_t m = b[i + 1];
    if (m == 0xFF) { ++i; continue; }                                  // fill byte
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD8)) { i += 2; continue; }    // no length
    if (m == 0xD9 || m == 0xDA) return std::nullopt;                    // end or scan before any frame
    const uint32_t len = Be16(b.data() + i + 2);
    if (len < 2) return std::nullopt;
    const bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
    if (sof) {
      if (i + 9 > b.size()) return std::nullopt;
      return ImageHeader{"JPEG", Be16(b.data() + i + 7), Be16(b.data() + i + 5)};
    }
    i += 2 + len;
  }
  return std::nullopt;
}

std::optional<ImageHeader> SniffPnm(std::span<const uint8_t> b) {
  // "P1".."P6", then width and height as decimal numbers, whitespace and '#' comments between.
  size_t i = 2;
  int64_t v[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    while (i < b.size() && (std::isspace(b[i]) || b[i] == '#')) {
      if (b[i] == '#') {
        while (i < b.size() && b[i] != '\n' && b[i] != '\r') ++i;
      } else {
        ++i;
      }
    }
    if (i >= b.size() || !std::isdigit(b[i])) return std::nullopt;
    while (i < b.size() && std::isdigit(b[i])) {
      v[k] = v[k] * 10 + (b[i++] - '0');
      if (v[k] > (int64_t{1} << 40)) break;  // absurd already; keep it from overflowing
    }
  }
  return ImageHeader{"PNM", v[0], v[1]};
}

std::optional<ImageHeader> SniffTiff(std::span<const uint8_t> b) {
  // Classic TIFF: byte order, 42, offset of the first IFD; its entries: tag, type, count, value.
  if (b.size() < 8) return std::nullopt;
  const bool le = b[0] == 'I';
  auto u16 = [&](size_t at) { return le ? Le16(b.data() + at) : Be16(b.data() + at); };
  auto u32 = [&](size_t at) { return le ? Le32(b.data() + at) : Be32(b.data() + at); };
  if (u16(2) != 42) return std::nullopt;  // BigTIFF (43) is not read
  const size_t ifd = u32(4);
  if (ifd + 2 > b.size()) return std::nullopt;
  const size_t n = u16(ifd);
  int64_t width = -1, height = -1;
  for (size_t e = 0; e < n; ++e) {
    const size_t at = ifd + 2 + 12 * e;
    if (at + 12 > b.size()) break;
    const uint32_t tag = u16(at), type = u16(at + 2);
    const int64_t value = type == 3 ? int64_t{u16(at + 8)} : type == 4 ? int64_t{u32(at + 8)} : -1;
    if (tag == 256) width = value;
    if (tag == 257) height = value;
  }
  if (width < 0 || height < 0) return std::nullopt;
  return ImageHeader{"TIFF", width, height};
}

std::optional<ImageHeader> SniffBmp(std::span<const uint8_t> b) {
  if (b.size() < 26) return std::nullopt;
  if (Le32(b.data() + 14) == 12) {  // OS/2 core header: 16-bit sizes
    return ImageHeader{"BMP", Le16(b.data() + 18), Le16(b.data() + 20)};
  }
  const auto h = static_cast<int32_t>(Le32(b.data() + 22));  // negative: stored top-down
  return ImageHeader{"BMP", static_cast<int32_t>(Le32(b.data() + 18)), h < 0 ? -int64_t{h} : int64_t{h}};
}

cv::Mat Decode(const fs::path& path, const char* what) {
  const std::string name = std::string(what) + " " + path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(name + ": no such file");
  if (!fs::is_regular_file(path, ec)) throw IoError(name + ": not a regular file");
  const std::string bytes = ReadFileBytes(path, kMaxImageFileBytes, what);
  return DecodeImage({reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()}, name);
}

}  // namespace

std::optional<ImageHeader> SniffImageHeader(std::span<const uint8_t> b) {
  static constexpr uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (b.size() >= 8 && std::memcmp(b.data(), kPng, 8) == 0) return SniffPng(b);
  if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return SniffJpeg(b);
  if (b.size() >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6' && std::isspace(b[2])) return SniffPnm(b);
  if (b.size() >= 4 && ((b[0] == 'I' && b[1] == 'I') || (b[0] == 'M' && b[1] == 'M'))) return SniffTiff(b);
  if (b.size() >= 2 && b[0] == 'B' && b[1] == 'M') return SniffBmp(b);
  return std::nullopt;
}

cv::Mat DecodeImage(std::span<const uint8_t> bytes, const std::string& what) {
  if (bytes.empty()) throw IoError(what + ": the file is empty");
  const std::optional<ImageHeader> header = SniffImageHeader(bytes);
  if (!header) {
    throw IoError(what + ": cannot decode as an image (not PNG, JPEG, PNM, TIFF or BMP, or its header is cut)");
  }
  const std::string size = std::to_string(header->width) + "x" + std::to_string(header->height);
  if (header->width <= 0 || header->height <= 0) {
    throw IoError(what + ": the " + header->format + " header gives an empty size (" + size + ")");
  }
  if (header->width > kMaxImageSide || header->height > kMaxImageSide ||
      header->width * header->height > kMaxImagePixels) {
    throw IoError(what + ": the " + header->format + " header claims " + size + " pixels, over the limit of " +
                  std::to_string(kMaxImageSide) + " per side and " + std::to_string(kMaxImagePixels / 1'000'000) +
                  " Mpx (corrupt or hostile file); nothing was decoded");
  }
  cv::Mat image;
  try {
    // cv::imdecode wants a Mat header over the bytes; it does not modify them.
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<uint8_t*>(bytes.data()));
    image = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw IoError(what + ": cannot decode (" + e.err + ")");
  }
  if (image.empty()) {
    throw IoError(what + ": cannot decode as an image (truncated, empty or an unsupported format)");
  }
  if (image.cols != header->width || image.rows != header->height) {
    throw IoError(what + ": decoded " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                  " but the header says " + size);
  }
  return image;
}

cv::Mat ReadImage(const fs::path& path, const std::string& what) { return Decode(path, what.c_str()); }

namespace {

std::string Describe(const cv::Mat& m) {
  const int bits = m.depth() == CV_8U || m.depth() == CV_8S ? 8 : m.depth() <= CV_16S ? 16 : 32;
  return std::to_string(bits) + "-bit, " + std::to_string(m.channels()) + " channel" +
         (m.channels() == 1 ? "" : "s") + " (" + internal::TypeName(m.type()) + ")";
}

}  // namespace

cv::Mat ReadDepthImage(const fs::path& path) {
  cv::Mat image = Decode(path, "depth image");
  if (image.type() != CV_16UC1) {
    throw IoError("depth image " + path.string() + ": expected 16-bit single-channel depth, got " +
                  Describe(image));
  }
  return image;
}

cv::Mat ReadColorImage(const fs::path& path) {
  cv::Mat image = Decode(path, "colour image");
  if (image.depth() != CV_8U) {
    throw IoError("colour image " + path.string() + ": expected 8-bit colour, got " + Describe(image));
  }
  if (image.channels() == 3) return image;
  cv::Mat bgr;
  if (image.channels() == 1) {
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
  } else {
    throw IoError("colour image " + path.string() + ": expected 1, 3 or 4 channels, got " +
                  std::to_string(image.channels()));
  }
  return bgr;
}

void WriteImage(const fs::path& path, const cv::Mat& image) {
  if (image.empty()) throw InvalidArgument("WriteImage: image for " + path.string() + " is empty");
  const std::string ext = LowerExtension(path);
  if (image.depth() == CV_16U && ext != ".png" && ext != ".pgm" && ext != ".tif" && ext != ".tiff") {
    throw InvalidArgument("WriteImage: 16-bit image " + path.string() +
                          " must be written as .png, .pgm or .tiff (got '" + ext + "')");
  }
  WriteFileAtomically(path, [&](const fs::path& tmp) {
    bool ok = false;
    try {
      ok = cv::imwrite(tmp.string(), image);
    } catch (const cv::Exception& e) {
      throw IoError("cannot write image " + path.string() + ": " + e.err);
    }
    if (!ok) throw IoError("cannot write image " + path.string() + " (unsupported format or folder)");
  });
}

}  // namespace rgbdhand
