// ROS 1 bags through Debian's rosbag_storage and sensor_msgs: the reader behind OpenBagSource()
// (wrapped in rosbag_source.cpp) and WriteBag(). Built without them (RGBDHAND_HAVE_ROSBAG unset),
// both throw IoError saying so.
//
// Compiled as C++17 (see CMakeLists.txt): ROS 1's generated message headers use
// std::allocator<void>::rebind, which C++20 removed. So this file includes no header that needs
// C++20 (frame_source.h does, through pairing.h's std::span), and talks to rosbag_source.cpp
// through src/io/rosbag_impl.h.
//
// Reading goes through rosbag's index (rosbag::View). A bag whose index is missing (recording
// interrupted, file truncated) cannot be opened by rosbag_storage, and its C++ API has no reindex, so
// for that case alone this file walks the records in file order (the ROS bag 2.0 layout: records of
// header + data, messages inside chunks) with rosbag's own record constants and ros::Header for the
// fields, and delivers the messages before the damaged part. Compressed chunks are not salvaged.

#include <algorithm>
#include <cmath>
#include <cstring>
#include <deque>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <system_error>
#include <utility>

#include "internal/check.h"
#include "rgbdhand/calibration_io.h"
#include "rgbdhand/error.h"
#include "io/rosbag_impl.h"
#include "rgbdhand/rosbag_writer.h"

#if RGBDHAND_HAVE_ROSBAG
#include <ros/header.h>
#include <ros/serialization.h>
#include <rosbag/bag.h>
#include <rosbag/constants.h>
#include <rosbag/exceptions.h>
#include <rosbag/query.h>
#include <rosbag/view.h>
#include <roslz4/lz4s.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#endif

namespace rgbdhand {

namespace fs = std::filesystem;

#if !RGBDHAND_HAVE_ROSBAG

void WriteBag(const fs::path& path, const std::vector<RgbdFrame>&, const BagWriterOptions&) {
  throw IoError("cannot write " + path.string() + ": " + internal::kNoBagSupport);
}

#else  // RGBDHAND_HAVE_ROSBAG

namespace {

constexpr const char* kImageType = "sensor_msgs/Image";
constexpr const char* kCompressedType = "sensor_msgs/CompressedImage";
constexpr const char* kInfoType = "sensor_msgs/CameraInfo";
/// A depth frame waits at most this long (in its own stream's time) for a colour frame to pair with;
/// bounds the memory when the colour topic stops early.
constexpr int64_t kMaxColorWaitUs = 1'000'000;

int64_t ToUs(const ros::Time& t) { return int64_t(t.sec) * 1'000'000 + int64_t(t.nsec) / 1000; }

ros::Time FromUs(int64_t us) {
  if (us <= 0) us = 1;  // ROS reads time 0 as "unset"
  return ros::Time(uint32_t(us / 1'000'000), uint32_t(us % 1'000'000) * 1000);
}

enum class ImageKind { kDepth, kColor, kOther };

ImageKind ClassifyEncoding(const std::string& encoding) {
  if (encoding == "16UC1" || encoding == "mono16" || encoding == "32FC1") return ImageKind::kDepth;
  if (encoding == "bgr8" || encoding == "rgb8" || encoding == "bgra8" || encoding == "rgba8" ||
      encoding == "mono8") {
    return ImageKind::kColor;
  }
  return ImageKind::kOther;
}

/// CompressedImage formats of colour ("jpeg", "png", "bgr8; jpeg compressed bgr8"); depth published
/// through compressed_depth_image_transport says "16UC1; compressedDepth" and is not colour.
bool IsColorCompressedFormat(const std::string& format) {
  return format.find("compressedDepth") == std::string::npos && format.rfind("16UC1", 0) != 0 &&
         format.rfind("32FC1", 0) != 0;
}

/// The namespace a camera topic lives in: "/camera/depth/image_raw" -> "/camera/depth";
/// image_transport's "/compressed" suffix is dropped first.
std::string CameraNamespace(std::string topic) {
  const std::string suffix = "/compressed";
  if (topic.size() > suffix.size() && topic.compare(topic.size() - suffix.size(), suffix.size(), suffix) == 0) {
    topic.resize(topic.size() - suffix.size());
  }
  const size_t slash = topic.rfind('/');
  return slash == std::string::npos ? std::string() : topic.substr(0, slash);
}

std::string Join(const std::vector<std::string>& items) {
  std::string s;
  for (const auto& i : items) s += (s.empty() ? "" : ", ") + i;
  return s.empty() ? "(none)" : s;
}

/// Checks that an Image's buffer holds height rows of `step` bytes, each >= width * bytes_per_pixel.
void CheckImageBuffer(const sensor_msgs::Image& m, int bytes_per_pixel, const std::string& where) {
  const uint64_t row = uint64_t(m.width) * uint64_t(bytes_per_pixel);
  if (m.width == 0 || m.height == 0 || m.step < row || uint64_t(m.step) * m.height > m.data.size()) {
    throw IoError(where + ": malformed " + m.encoding + " image (" + std::to_string(m.width) + "x" +
                  std::to_string(m.height) + ", step " + std::to_string(m.step) + ", " +
                  std::to_string(m.data.size()) + " data bytes)");
  }
}

bool HostIsBigEndian() {
  const uint16_t one = 1;
  uint8_t first = 0;
  std::memcpy(&first, &one, 1);
  return first == 0;
}

/// A view of the message's pixels (no copy); valid while `m` lives.
cv::Mat WrapImage(const sensor_msgs::Image& m, int type) {
  return cv::Mat(int(m.height), int(m.width), type, const_cast<uint8_t*>(m.data.data()), m.step);
}

/// sensor_msgs/Image depth (16UC1 / mono16 in mm, 32FC1 in metres) to CV_16UC1 millimetres; NaN,
/// infinity, <= 0 and values beyond 65.535 m become 0.
cv::Mat DecodeDepth(const sensor_msgs::Image& m, const std::string& where) {
  const bool swap = bool(m.is_bigendian) != HostIsBigEndian();
  if (m.encoding == "16UC1" || m.encoding == "mono16") {
    CheckImageBuffer(m, 2, where);
    cv::Mat out = WrapImage(m, CV_16UC1).clone();
    if (swap) {
      for (int r = 0; r < out.rows; ++r) {
        uint16_t* p = out.ptr<uint16_t>(r);
        for (int c = 0; c < out.cols; ++c) p[c] = uint16_t((p[c] >> 8) | (p[c] << 8));
      }
    }
    return out;
  }
  if (m.encoding == "32FC1") {
    CheckImageBuffer(m, 4, where);
    const cv::Mat metres = WrapImage(m, CV_32FC1);
    cv::Mat out(metres.size(), CV_16UC1);
    for (int r = 0; r < metres.rows; ++r) {
      const uint8_t* s = metres.ptr<uint8_t>(r);
      uint16_t* o = out.ptr<uint16_t>(r);
      for (int c = 0; c < metres.cols; ++c) {
        uint8_t b[4];
        std::memcpy(b, s + 4 * c, 4);
        if (swap) {
          std::swap(b[0], b[3]);
          std::swap(b[1], b[2]);
        }
        float v_m = 0;
        std::memcpy(&v_m, b, 4);
        const double mm = double(v_m) * 1000.0 + 0.5;
        o[c] = (mm >= 1.0 && mm < 65536.0) ? uint16_t(mm) : 0;  // false for NaN
      }
    }
    return out;
  }
  throw IoError(where + ": depth encoding '" + m.encoding + "' is not supported (16UC1, mono16, 32FC1)");
}

cv::Mat DecodeColor(const sensor_msgs::Image& m, const std::string& where) {
  cv::Mat out;
  if (m.encoding == "bgr8" || m.encoding == "rgb8") {
    CheckImageBuffer(m, 3, where);
    const cv::Mat in = WrapImage(m, CV_8UC3);
    if (m.encoding == "bgr8") {
      out = in.clone();
    } else {
      cv::cvtColor(in, out, cv::COLOR_RGB2BGR);
    }
  } else if (m.encoding == "bgra8" || m.encoding == "rgba8") {
    CheckImageBuffer(m, 4, where);
    cv::cvtColor(WrapImage(m, CV_8UC4), out, m.encoding == "bgra8" ? cv::COLOR_BGRA2BGR : cv::COLOR_RGBA2BGR);
  } else if (m.encoding == "mono8") {
    CheckImageBuffer(m, 1, where);
    cv::cvtColor(WrapImage(m, CV_8UC1), out, cv::COLOR_GRAY2BGR);
  } else {
    throw IoError(where + ": colour encoding '" + m.encoding +
                  "' is not supported (bgr8, rgb8, bgra8, rgba8, mono8)");
  }
  return out;
}

cv::Mat DecodeCompressed(const sensor_msgs::CompressedImage& m, const std::string& where) {
  if (m.data.empty()) throw IoError(where + ": empty CompressedImage");
  return internal::DecodeCompressedBgr(m.data.data(), m.data.size(), where + ": CompressedImage (format '" + m.format + "')");
}

CameraIntrinsics IntrinsicsFromInfo(const sensor_msgs::CameraInfo& info, std::vector<std::string>* notes) {
  CameraIntrinsics k;
  k.fx = info.K[0];
  k.fy = info.K[4];
  k.cx = info.K[2];
  k.cy = info.K[5];
  k.width = int(info.width);
  k.height = int(info.height);
  if (info.distortion_model == "plumb_bob" || info.distortion_model == "rational_polynomial" ||
      info.distortion_model.empty()) {
    for (size_t i = 0; i < std::min<size_t>(5, info.D.size()); ++i) k.distortion[i] = info.D[i];
    if (info.D.size() > 5 && std::any_of(info.D.begin() + 5, info.D.end(), [](double d) { return d != 0; })) {
      notes->push_back("CameraInfo " + info.distortion_model +
                       " coefficients k4..k6 are ignored (only k1, k2, p1, p2, k3 are modelled)");
    }
  } else {
    notes->push_back("CameraInfo distortion model '" + info.distortion_model + "' is not modelled; ignored");
  }
  return k;
}

// ---- Messages, from the index or salvaged ---------------------------------------------------

/// One message of the bag in stream order, either through rosbag's index or, for a bag without an
/// index, as the byte range of its serialised data.
struct BagMessage {
  std::string topic;
  std::string datatype;
  int64_t bag_time_us = 0;
  int64_t index = 0;  ///< Position among the messages of the selected topics.
  std::shared_ptr<const rosbag::MessageInstance> instance;  ///< Not assignable itself, hence shared.
  uint64_t offset = 0;  ///< Salvaged: where the serialised message starts in the file.
  uint32_t length = 0;
};

struct TopicEntry {
  std::string datatype;
  int64_t count = 0;
  std::optional<BagMessage> first;
};

// ---- Checking a bag before rosbag_storage reads it (fuzzing, issue 10) ------------------------
// rosbag_storage, and ros::Header::parse under it, trust the lengths inside a bag: a header field
// running past its record, an index entry pointing outside its chunk or a message data vector
// claiming 4 GB make them read out of bounds or allocate without limit. So a bag is only handed to
// rosbag::Bag::open after CheckBagStructure() found every record, chunk and index entry in bounds
// and consistent; otherwise its records are salvaged in file order (SalvagedBag, which parses with
// ParseFields), and message bytes are checked by CheckMessageLengths() before deserialisation.

using Fields = std::map<std::string, std::string>;

uint32_t Le32(const uint8_t* p) {
  return uint32_t(p[0]) | uint32_t(p[1]) << 8 | uint32_t(p[2]) << 16 | uint32_t(p[3]) << 24;
}

uint64_t Le64(const std::string& s) {
  uint64_t v = 0;
  for (size_t i = 0; i < 8; ++i) v |= uint64_t(uint8_t(s[i])) << (8 * i);
  return v;
}

/// ros::Header::parse with bounds checks: length-prefixed "name=value" fields that fill exactly
/// `size` bytes (ros::Header::parse reads past the buffer when a length is too large).
bool ParseFields(const uint8_t* p, size_t size, Fields* out) {
  out->clear();
  size_t i = 0;
  while (i < size) {
    if (size - i < 4) return false;
    const uint32_t len = Le32(p + i);
    i += 4;
    if (len > size - i || len > 1000000) return false;
    const char* f = reinterpret_cast<const char*>(p + i);
    const char* eq = static_cast<const char*>(std::memchr(f, '=', len));
    if (!eq) return false;
    const size_t n = size_t(eq - f);
    (*out)[std::string(f, n)] = std::string(eq + 1, len - n - 1);
    i += len;
  }
  return true;
}

/// A field of exactly `bytes` bytes (rosbag's fixed-size fields), or nullptr.
const std::string* FixedField(const Fields& f, const std::string& name, size_t bytes) {
  const auto it = f.find(name);
  return it != f.end() && it->second.size() == bytes ? &it->second : nullptr;
}

int Op(const Fields& f) {
  const std::string* op = FixedField(f, rosbag::OP_FIELD_NAME, 1);
  return op ? uint8_t((*op)[0]) : -1;
}

/// Bytes by offset: a file (read piecewise, bags can be large) or a decompressed chunk in memory.
class ByteSource {
 public:
  explicit ByteSource(const fs::path& path) : in_(std::make_unique<std::ifstream>(path, std::ios::binary)) {
    std::error_code ec;
    size_ = fs::file_size(path, ec);
    if (ec || !*in_) size_ = 0;
  }
  ByteSource(const uint8_t* data, uint64_t size) : data_(data), size_(size) {}
  uint64_t size() const { return size_; }
  /// Bytes [offset, offset + n), or false when they are not all there.
  bool Read(uint64_t offset, uint64_t n, std::vector<uint8_t>* out) const {
    if (offset > size_ || n > size_ - offset) return false;
    out->resize(size_t(n));
    if (data_) {
      if (n) std::memcpy(out->data(), data_ + offset, size_t(n));
      return true;
    }
    in_->clear();
    in_->seekg(std::streamoff(offset));
    return bool(in_->read(reinterpret_cast<char*>(out->data()), std::streamsize(n)));
  }

 private:
  std::unique_ptr<std::ifstream> in_;
  const uint8_t* data_ = nullptr;
  uint64_t size_ = 0;
};

struct Record {
  uint64_t offset = 0;
  Fields fields;
  uint64_t data_offset = 0;
  uint32_t data_length = 0;
};

/// The records in bytes [begin, end) of `src`; false (with `problem`) when one is cut off or damaged.
bool WalkRecords(const ByteSource& src, uint64_t begin, uint64_t end, std::vector<Record>* out, std::string* problem) {
  uint64_t at = begin;
  std::vector<uint8_t> bytes;
  while (at < end) {
    Record r;
    r.offset = at;
    if (end - at < 4 || !src.Read(at, 4, &bytes)) break;
    const uint32_t header_length = Le32(bytes.data());
    if (end - at - 4 < uint64_t(header_length) + 4 || !src.Read(at + 4, uint64_t(header_length) + 4, &bytes) ||
        !ParseFields(bytes.data(), header_length, &r.fields)) {
      break;
    }
    r.data_length = Le32(bytes.data() + header_length);
    r.data_offset = at + 8 + header_length;
    if (end - r.data_offset < r.data_length) break;
    out->push_back(std::move(r));
    at = out->back().data_offset + out->back().data_length;
  }
  if (at == end) return true;
  *problem = "truncated or damaged record at byte " + std::to_string(at);
  return false;
}

/// Empty when rosbag_storage can safely open and read the bag in `file`, else what is wrong.
std::string CheckBagStructure(const fs::path& path) {
  const ByteSource file(path);
  const std::string magic = "#ROSBAG V" + rosbag::VERSION + "\n";
  std::vector<uint8_t> bytes;
  if (!file.Read(0, magic.size(), &bytes) || std::memcmp(bytes.data(), magic.data(), magic.size()) != 0) {
    return "not a ROS bag " + rosbag::VERSION;
  }
  std::vector<Record> records;
  std::string problem;
  if (!WalkRecords(file, magic.size(), file.size(), &records, &problem)) return problem;
  if (records.empty() || Op(records[0].fields) != rosbag::OP_FILE_HEADER) return "no file header record";
  const Fields& head = records[0].fields;
  const std::string* index_pos = FixedField(head, rosbag::INDEX_POS_FIELD_NAME, 8);
  const std::string* conn_count = FixedField(head, rosbag::CONNECTION_COUNT_FIELD_NAME, 4);
  const std::string* chunk_count = FixedField(head, rosbag::CHUNK_COUNT_FIELD_NAME, 4);
  if (!index_pos || !conn_count || !chunk_count) return "damaged file header record";
  if (Le64(*index_pos) == 0) return "no index (the recording was not closed)";
  std::map<uint64_t, size_t> by_offset;
  for (size_t i = 0; i < records.size(); ++i) by_offset[records[i].offset] = i;
  const auto index = by_offset.find(Le64(*index_pos));
  if (index == by_offset.end()) return "the index position is not a record";
  const uint32_t connections = Le32(reinterpret_cast<const uint8_t*>(conn_count->data()));
  const uint32_t chunks = Le32(reinterpret_cast<const uint8_t*>(chunk_count->data()));
  if (uint64_t(index->second) + connections + chunks > records.size()) return "the index is cut off";
  const auto check_connection = [&](const Record& r, const ByteSource& src) {
    Fields data;
    return FixedField(r.fields, rosbag::CONNECTION_FIELD_NAME, 4) && r.fields.count(rosbag::TOPIC_FIELD_NAME) &&
           src.Read(r.data_offset, r.data_length, &bytes) && ParseFields(bytes.data(), r.data_length, &data);
  };
  for (uint32_t i = 0; i < connections; ++i) {
    const Record& r = records[index->second + i];
    if (Op(r.fields) != rosbag::OP_CONNECTION || !check_connection(r, file)) return "damaged connection record in the index";
  }
  for (uint32_t i = 0; i < chunks; ++i) {
    const Record& info = records[index->second + connections + i];
    const std::string* ver = FixedField(info.fields, rosbag::VER_FIELD_NAME, 4);
    const std::string* pos = FixedField(info.fields, rosbag::CHUNK_POS_FIELD_NAME, 8);
    const std::string* count = FixedField(info.fields, rosbag::COUNT_FIELD_NAME, 4);
    if (Op(info.fields) != rosbag::OP_CHUNK_INFO || !ver || !pos || !count ||
        !FixedField(info.fields, rosbag::START_TIME_FIELD_NAME, 8) || !FixedField(info.fields, rosbag::END_TIME_FIELD_NAME, 8) ||
        Le32(reinterpret_cast<const uint8_t*>(ver->data())) != rosbag::CHUNK_INFO_VERSION ||
        uint64_t(Le32(reinterpret_cast<const uint8_t*>(count->data()))) * 8 != info.data_length) {
      return "damaged chunk info record";
    }
    std::set<uint32_t> chunk_connections;
    if (!file.Read(info.data_offset, info.data_length, &bytes)) return "damaged chunk info record";
    for (uint32_t k = 0; k < info.data_length / 8; ++k) chunk_connections.insert(Le32(bytes.data() + 8 * k));
    const auto chunk_at = by_offset.find(Le64(*pos));
    if (chunk_at == by_offset.end() || chunk_at->second + chunk_connections.size() >= records.size()) {
      return "a chunk info record points at no chunk";
    }
    const Record& chunk = records[chunk_at->second];
    const std::string* compression = chunk.fields.count(rosbag::COMPRESSION_FIELD_NAME) ? &chunk.fields.at(rosbag::COMPRESSION_FIELD_NAME) : nullptr;
    const std::string* size = FixedField(chunk.fields, rosbag::SIZE_FIELD_NAME, 4);
    if (Op(chunk.fields) != rosbag::OP_CHUNK || !compression || !size) return "damaged chunk record";
    const uint32_t plain_size = Le32(reinterpret_cast<const uint8_t*>(size->data()));
    std::vector<uint8_t> plain;
    if (*compression == rosbag::COMPRESSION_NONE) {
      if (plain_size != chunk.data_length) return "chunk size does not match its data";
      if (!file.Read(chunk.data_offset, chunk.data_length, &plain)) return "damaged chunk record";
    } else if (*compression == rosbag::COMPRESSION_LZ4) {
      // LZ4 expands at most about 255 times; anything more is a corrupt size, not a chunk.
      if (plain_size > 255 * uint64_t(chunk.data_length) + 64 || plain_size > (1u << 30)) return "implausible chunk size";
      std::vector<uint8_t> in;
      if (!file.Read(chunk.data_offset, chunk.data_length, &in)) return "damaged chunk record";
      plain.resize(plain_size);
      unsigned int out_size = plain_size;
      if (roslz4_buffToBuffDecompress(reinterpret_cast<char*>(in.data()), chunk.data_length,
                                      reinterpret_cast<char*>(plain.data()), &out_size) != ROSLZ4_OK ||
          out_size != plain_size) {
        return "a chunk does not decompress";
      }
    } else {
      return "chunk compression '" + *compression + "' is not supported (none or lz4)";
    }
    const ByteSource inner(plain.data(), plain.size());
    std::vector<Record> inside;
    if (!WalkRecords(inner, 0, plain.size(), &inside, &problem)) return problem + " inside a chunk";
    std::set<uint64_t> messages;
    for (const Record& r : inside) {
      const int op = Op(r.fields);
      if (op == rosbag::OP_MSG_DATA && FixedField(r.fields, rosbag::CONNECTION_FIELD_NAME, 4) &&
          FixedField(r.fields, rosbag::TIME_FIELD_NAME, 8)) {
        messages.insert(r.offset);
      } else if (op != rosbag::OP_CONNECTION || !check_connection(r, inner)) {
        return "damaged record inside a chunk";
      }
    }
    // rosbag reads one index record per connection right after the chunk.
    for (size_t k = 1; k <= chunk_connections.size(); ++k) {
      const Record& idx = records[chunk_at->second + k];
      const std::string* iver = FixedField(idx.fields, rosbag::VER_FIELD_NAME, 4);
      const std::string* icount = FixedField(idx.fields, rosbag::COUNT_FIELD_NAME, 4);
      if (Op(idx.fields) != rosbag::OP_INDEX_DATA || !iver || !icount || !FixedField(idx.fields, rosbag::CONNECTION_FIELD_NAME, 4) ||
          Le32(reinterpret_cast<const uint8_t*>(iver->data())) != rosbag::INDEX_VERSION ||
          uint64_t(Le32(reinterpret_cast<const uint8_t*>(icount->data()))) * 12 != idx.data_length ||
          !file.Read(idx.data_offset, idx.data_length, &bytes)) {
        return "damaged index record after a chunk";
      }
      for (uint32_t e = 0; e < idx.data_length / 12; ++e) {
        if (!messages.count(Le32(bytes.data() + 12 * e + 8))) return "an index entry points at no message";
      }
    }
  }
  return "";
}

/// Checks that the serialised message's strings and arrays fit in its bytes, so that
/// ros::serialization (which sizes a vector before checking the stream) cannot allocate more than
/// the message holds. Covers the types read here; false when a length runs past the end.
class LengthWalker {
 public:
  LengthWalker(const uint8_t* p, size_t n) : p_(p), n_(n) {}
  bool Skip(size_t bytes) {
    if (n_ - at_ < bytes) return ok_ = false;
    at_ += bytes;
    return true;
  }
  bool Array(size_t element_bytes) {  // uint32 count, then count elements (strings: element 1 byte)
    if (!ok_ || n_ - at_ < 4) return ok_ = false;
    const uint64_t count = Le32(p_ + at_);
    at_ += 4;
    if (count * element_bytes > n_ - at_) return ok_ = false;
    at_ += size_t(count * element_bytes);
    return true;
  }
  void Header() {
    Skip(12);  // seq, stamp
    Array(1);  // frame_id
  }
  bool ok() const { return ok_; }

 private:
  const uint8_t* p_;
  size_t n_, at_ = 0;
  bool ok_ = true;
};

bool CheckMessageLengths(const std::string& datatype, const uint8_t* p, size_t n) {
  LengthWalker w(p, n);
  w.Header();
  if (datatype == "sensor_msgs/Image") {
    w.Skip(8), w.Array(1), w.Skip(5), w.Array(1);  // height width, encoding, is_bigendian step, data
  } else if (datatype == "sensor_msgs/CompressedImage") {
    w.Array(1), w.Array(1);  // format, data
  } else if (datatype == "sensor_msgs/CameraInfo") {
    w.Skip(8), w.Array(1), w.Array(8);  // height width, distortion_model, D (the rest is fixed-size)
  }
  return w.ok();
}

/// The records of a bag read in file order, for bags rosbag cannot open (no index).
class SalvagedBag {
 public:
  struct Message {
    uint32_t conn = 0;
    int64_t time_us = 0;
    uint64_t offset = 0;
    uint32_t length = 0;
  };
  struct Connection {
    std::string topic;
    std::string datatype;
  };

  /// Walks the file; stops at the first damaged record (fault() then says where).
  /// \throws IoError when the file is not a ROS bag 2.0 at all.
  explicit SalvagedBag(const fs::path& path) : path_(path), in_(path, std::ios::binary) {
    std::error_code ec;
    file_size_ = fs::file_size(path, ec);
    const std::string magic = "#ROSBAG V" + rosbag::VERSION + "\n";
    std::string head(magic.size(), '\0');
    if (ec || !in_.read(head.data(), std::streamsize(head.size())) || head != magic) {
      throw IoError(path.string() + " is not a ROS bag (version " + rosbag::VERSION + " expected)");
    }
    Scan(magic.size(), file_size_, /*inside_chunk=*/false);
  }

  const std::vector<Message>& messages() const { return messages_; }
  const std::map<uint32_t, Connection>& connections() const { return connections_; }
  const std::string& fault() const { return fault_; }

  template <class T>
  boost::shared_ptr<T> Instantiate(uint64_t offset, uint32_t length) const {
    std::vector<uint8_t> bytes(length);
    if (!ReadAt(offset, bytes.data(), length)) throw IoError("cannot read message bytes");
    if (!CheckMessageLengths(ros::message_traits::datatype<T>(), bytes.data(), bytes.size())) {
      throw IoError("a length inside the message runs past its " + std::to_string(length) + " bytes");
    }
    auto msg = boost::make_shared<T>();
    ros::serialization::IStream stream(bytes.data(), length);
    ros::serialization::deserialize(stream, *msg);
    return msg;
  }

 private:
  bool ReadAt(uint64_t offset, void* out, uint64_t n) const {
    if (offset + n > file_size_) return false;
    in_.clear();
    in_.seekg(std::streamoff(offset));
    return bool(in_.read(static_cast<char*>(out), std::streamsize(n)));
  }

  bool ReadU32(uint64_t offset, uint32_t* v) const {
    uint8_t b[4];
    if (!ReadAt(offset, b, 4)) return false;
    *v = uint32_t(b[0]) | uint32_t(b[1]) << 8 | uint32_t(b[2]) << 16 | uint32_t(b[3]) << 24;
    return true;
  }

  static std::string Field(const std::map<std::string, std::string>& fields, const std::string& name) {
    const auto it = fields.find(name);
    return it == fields.end() ? std::string() : it->second;
  }

  static uint32_t U32(const std::string& s) {
    uint32_t v = 0;
    for (size_t i = 0; i < std::min<size_t>(4, s.size()); ++i) v |= uint32_t(uint8_t(s[i])) << (8 * i);
    return v;
  }

  /// Parses the record header at `offset`; false when the header is cut off or malformed. The data
  /// (data_offset, data_length) may still run past `end`: the caller checks.
  bool ReadHeader(uint64_t offset, uint64_t end, std::map<std::string, std::string>* fields,
                  uint64_t* data_offset, uint32_t* data_length) const {
    uint32_t header_length = 0;
    if (offset + 4 > end || !ReadU32(offset, &header_length) || offset + 4 + header_length + 4 > end) return false;
    std::vector<uint8_t> bytes(header_length);
    if (!ReadAt(offset + 4, bytes.data(), header_length)) return false;
    if (!ParseFields(bytes.data(), header_length, fields)) return false;
    if (!ReadU32(offset + 4 + header_length, data_length)) return false;
    *data_offset = offset + 4 + header_length + 4;
    return true;
  }

  void Fail(uint64_t offset, const std::string& what) {
    if (fault_.empty()) {
      fault_ = what + " at byte " + std::to_string(offset) + " of " + std::to_string(file_size_);
    }
  }

  void Scan(uint64_t offset, uint64_t end, bool inside_chunk) {
    while (offset < end && fault_.empty()) {
      std::map<std::string, std::string> fields;
      uint64_t data_offset = 0;
      uint32_t data_length = 0;
      if (!ReadHeader(offset, end, &fields, &data_offset, &data_length)) {
        Fail(offset, inside_chunk ? "truncated or damaged record inside a chunk" : "truncated or damaged record");
        return;
      }
      const std::string op = Field(fields, rosbag::OP_FIELD_NAME);
      const uint8_t code = op.size() == 1 ? uint8_t(op[0]) : 0;
      const bool cut_off = data_offset + data_length > end;
      if (code == rosbag::OP_CHUNK) {
        const std::string compression = Field(fields, rosbag::COMPRESSION_FIELD_NAME);
        if (compression != rosbag::COMPRESSION_NONE) {
          Fail(offset, "chunk compressed with " + compression + " (only uncompressed chunks can be salvaged)");
          return;
        }
        // A cut-off chunk still holds the complete messages before the cut.
        Scan(data_offset, std::min<uint64_t>(data_offset + data_length, end), true);
        if (cut_off) Fail(end, "chunk cut off");
      } else if (cut_off) {
        Fail(offset, inside_chunk ? "record inside a chunk cut off" : "record cut off");
        return;
      } else if (code == rosbag::OP_CONNECTION) {
        Connection c;
        c.topic = Field(fields, rosbag::TOPIC_FIELD_NAME);
        std::vector<uint8_t> data(data_length);
        Fields connection;
        if (!ReadAt(data_offset, data.data(), data_length) || !ParseFields(data.data(), data_length, &connection)) {
          Fail(offset, "damaged connection record");
          return;
        }
        c.datatype = Field(connection, rosbag::TYPE_FIELD_NAME);
        connections_[U32(Field(fields, rosbag::CONNECTION_FIELD_NAME))] = c;
      } else if (code == rosbag::OP_MSG_DATA) {
        const std::string t = Field(fields, rosbag::TIME_FIELD_NAME);
        const int64_t time_us = t.size() == 8 ? (int64_t(U32(t.substr(0, 4))) * 1'000'000 + int64_t(U32(t.substr(4, 4))) / 1000) : 0;
        messages_.push_back({U32(Field(fields, rosbag::CONNECTION_FIELD_NAME)), time_us, data_offset, data_length});
      }
      offset = data_offset + data_length;  // file header, index and chunk-info records are skipped
    }
  }

  fs::path path_;
  mutable std::ifstream in_;
  uint64_t file_size_ = 0;
  std::vector<Message> messages_;
  std::map<uint32_t, Connection> connections_;
  std::string fault_;
};

// ---- The source -----------------------------------------------------------------------------

class BagSource final : public internal::BagReader {
 public:
  BagSource(const fs::path& path, const internal::BagReadOptions& options) : path_(path), options_(options) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) throw IoError("ROS bag " + path.string() + " does not exist");
    // rosbag_storage trusts the file's lengths and offsets: only a bag whose structure checks out
    // is handed to it (see CheckBagStructure); any other is salvaged in file order.
    std::string problem = CheckBagStructure(path);
    if (problem.empty()) {
      try {
        bag_ = std::make_unique<rosbag::Bag>();
        bag_->open(path.string(), rosbag::bagmode::Read);
      } catch (const std::exception& e) {  // rosbag::BagException, and std::runtime_error from ros::Time
        problem = e.what();
      }
    }
    if (!problem.empty()) {
      bag_.reset();
      salvaged_ = std::make_unique<SalvagedBag>(path);  // throws when it is no bag at all
      Warn(path.string() + ": rosbag cannot open it (" + problem +
           "); reading the records in file order instead (the bag is probably truncated; "
           "`rosbag reindex` can repair it)");
    }
    Catalog();
    ChooseTopics();
    BuildCalibration();
    StartStream();
  }

  std::string Describe() const override {
    std::string s = "ROS bag " + path_.string() + ": depth " + depth_topic_ + " (" +
                    std::to_string(topics_.at(depth_topic_).count) + " messages)";
    s += color_topic_.empty() ? ", no colour" : ", colour " + color_topic_;
    if (!info_topic_.empty()) s += ", info " + info_topic_;
    return s;
  }
  int SizeHint() const override { return int(topics_.at(depth_topic_).count); }
  const RgbdCalibration& calibration() const override { return calibration_; }

  std::optional<RgbdFrame> Next() override {
    for (;;) {
      if (!pending_depth_.empty()) {
        const Pending& d = pending_depth_.front();
        const bool color_settled = color_topic_.empty() || stream_ended_ ||
                                   latest_color_us_ > d.stamp_us + options_.max_drift_us ||
                                   latest_depth_us_ > d.stamp_us + kMaxColorWaitUs;
        if (color_settled) return Emit();
      }
      if (stream_ended_) {
        if (!fault_.empty()) {
          const std::string f = std::exchange(fault_, std::string());
          throw IoError(f);
        }
        return std::nullopt;
      }
      Pull();
    }
  }

 private:
  struct Pending {
    BagMessage msg;
    int64_t stamp_us = 0;
    boost::shared_ptr<sensor_msgs::Image> image;
    boost::shared_ptr<sensor_msgs::CompressedImage> compressed;
  };

  std::string Where(const BagMessage& m) const {
    return path_.string() + " message " + std::to_string(m.index) + " (" + m.topic + ")";
  }

  template <class T>
  boost::shared_ptr<T> Instantiate(const BagMessage& m) const {
    try {
      boost::shared_ptr<T> msg;
      if (m.instance) {
        // The bytes are checked before deserialisation (CheckMessageLengths), so they are copied
        // out rather than handed to MessageInstance::instantiate.
        const rosbag::MessageInstance& mi = *m.instance;
        const std::string md5 = ros::message_traits::md5sum<T>();
        if (mi.getMD5Sum() == md5 || mi.getMD5Sum() == "*") {
          std::vector<uint8_t> bytes(mi.size());
          ros::serialization::OStream out(bytes.data(), uint32_t(bytes.size()));
          mi.write(out);
          if (!CheckMessageLengths(ros::message_traits::datatype<T>(), bytes.data(), bytes.size())) {
            throw IoError("a length inside the message runs past its " + std::to_string(bytes.size()) + " bytes");
          }
          msg = boost::make_shared<T>();
          ros::serialization::IStream in(bytes.data(), uint32_t(bytes.size()));
          ros::serialization::deserialize(in, *msg);
        }
      } else {
        msg = salvaged_->Instantiate<T>(m.offset, m.length);
      }
      if (!msg) throw IoError("message is not a " + m.datatype);
      return msg;
    } catch (const std::exception& e) {
      throw IoError(Where(m) + ": cannot read the message: " + e.what());
    }
  }

  void Catalog() {
    if (bag_) {
      try {
        rosbag::View all(*bag_);
        std::set<std::string> seen;
        for (const rosbag::ConnectionInfo* c : all.getConnections()) {
          if (!seen.insert(c->topic).second) continue;
          rosbag::View one(*bag_, rosbag::TopicQuery(c->topic));
          TopicEntry& t = topics_[c->topic];
          t.datatype = c->datatype;
          t.count = one.size();
          rosbag::View::iterator first = one.begin();  // *first lives in the iterator
          if (first != one.end()) {
            const rosbag::MessageInstance& mi = *first;
            t.first = BagMessage{mi.getTopic(), mi.getDataType(), ToUs(mi.getTime()), 0, std::make_shared<const rosbag::MessageInstance>(mi), 0, 0};
          }
        }
      } catch (const IoError&) {
        throw;
      } catch (const std::exception& e) {  // rosbag::BagException, std::runtime_error from ros::Time
        throw IoError(path_.string() + ": cannot read the bag's index: " + e.what());
      }
    } else {
      for (const auto& m : salvaged_->messages()) {
        const auto c = salvaged_->connections().find(m.conn);
        if (c == salvaged_->connections().end()) continue;
        TopicEntry& t = topics_[c->second.topic];
        t.datatype = c->second.datatype;
        if (t.count++ == 0) {
          t.first = BagMessage{c->second.topic, c->second.datatype, m.time_us, 0, nullptr, m.offset, m.length};
        }
      }
    }
    if (topics_.empty()) {
      throw IoError(path_.string() + " holds no messages" +
                    (salvaged_ && !salvaged_->fault().empty() ? " (" + salvaged_->fault() + ")" : ""));
    }
  }

  std::vector<std::string> TopicsOfType(const std::string& type) const {
    std::vector<std::string> out;
    for (const auto& [name, t] : topics_) {
      if (t.datatype == type) out.push_back(name);
    }
    return out;
  }

  ImageKind KindOf(const std::string& topic) {
    const TopicEntry& t = topics_.at(topic);
    if (!t.first) return ImageKind::kOther;
    if (t.datatype == kImageType) return ClassifyEncoding(Instantiate<sensor_msgs::Image>(*t.first)->encoding);
    if (t.datatype == kCompressedType) {
      return IsColorCompressedFormat(Instantiate<sensor_msgs::CompressedImage>(*t.first)->format) ? ImageKind::kColor
                                                                                                  : ImageKind::kOther;
    }
    return ImageKind::kOther;
  }

  std::string AllTopics() const {
    std::vector<std::string> all;
    for (const auto& [name, t] : topics_) all.push_back(name + " [" + t.datatype + "]");
    return Join(all);
  }

  void ChooseTopics() {
    const std::vector<std::string> images = TopicsOfType(kImageType);
    std::vector<std::string> depth_candidates, color_candidates;
    for (const auto& t : images) {
      const ImageKind k = KindOf(t);
      if (k == ImageKind::kDepth) depth_candidates.push_back(t);
      if (k == ImageKind::kColor) color_candidates.push_back(t);
    }
    for (const auto& t : TopicsOfType(kCompressedType)) {
      if (KindOf(t) == ImageKind::kColor) color_candidates.push_back(t);
    }
    // Depth.
    if (!options_.depth_topic.empty()) {
      const auto it = topics_.find(options_.depth_topic);
      if (it == topics_.end() || it->second.datatype != kImageType) {
        throw IoError(path_.string() + ": --depth-topic " + options_.depth_topic +
                      (it == topics_.end() ? " is not in the bag" : " is not a sensor_msgs/Image topic") +
                      "; depth topics: " + Join(depth_candidates) + "; all topics: " + AllTopics());
      }
      depth_topic_ = options_.depth_topic;
    } else if (depth_candidates.size() == 1) {
      depth_topic_ = depth_candidates[0];
    } else if (depth_candidates.empty()) {
      throw IoError(path_.string() + ": no depth topic (sensor_msgs/Image with encoding 16UC1, mono16 or "
                    "32FC1); topics: " + AllTopics() + "; choose one with --depth-topic");
    } else {
      throw IoError(path_.string() + ": several depth topics: " + Join(depth_candidates) +
                    "; choose one with --depth-topic");
    }
    // Colour.
    if (options_.color_topic == "none") {
      color_topic_.clear();
    } else if (!options_.color_topic.empty()) {
      const auto it = topics_.find(options_.color_topic);
      if (it == topics_.end() || (it->second.datatype != kImageType && it->second.datatype != kCompressedType)) {
        throw IoError(path_.string() + ": --color-topic " + options_.color_topic +
                      (it == topics_.end() ? " is not in the bag" : " is not an Image or CompressedImage topic") +
                      "; colour topics: " + Join(color_candidates) + " (or 'none' for depth only)");
      }
      color_topic_ = options_.color_topic;
    } else if (color_candidates.size() == 1) {
      color_topic_ = color_candidates[0];
    } else if (color_candidates.size() > 1) {
      throw IoError(path_.string() + ": several colour topics: " + Join(color_candidates) +
                    "; choose one with --color-topic (or --color-topic none for depth only)");
    } else {
      Warn(path_.string() + ": no colour topic; depth only");
    }
    if (!color_topic_.empty()) color_compressed_ = topics_.at(color_topic_).datatype == kCompressedType;
    // CameraInfo.
    const std::vector<std::string> infos = TopicsOfType(kInfoType);
    if (!options_.info_topic.empty()) {
      if (std::find(infos.begin(), infos.end(), options_.info_topic) == infos.end()) {
        throw IoError(path_.string() + ": --info-topic " + options_.info_topic +
                      " is not a sensor_msgs/CameraInfo topic of the bag; CameraInfo topics: " + Join(infos));
      }
      info_topic_ = options_.info_topic;
    } else {
      for (const auto& t : infos) {
        if (CameraNamespace(t) == CameraNamespace(depth_topic_)) info_topic_ = t;
      }
    }
    if (!color_topic_.empty() && CameraNamespace(color_topic_) != CameraNamespace(depth_topic_)) {
      for (const auto& t : infos) {
        if (CameraNamespace(t) == CameraNamespace(color_topic_) && t != info_topic_) color_info_topic_ = t;
      }
    }
  }

  void BuildCalibration() {
    const TopicEntry& depth = topics_.at(depth_topic_);
    if (!depth.first) throw IoError(path_.string() + ": depth topic " + depth_topic_ + " has no messages");
    const auto first_depth = Instantiate<sensor_msgs::Image>(*depth.first);
    // Sizes come from the message fields; a corrupt one would overflow cv::Size::area() (int).
    constexpr uint32_t kMaxSide = 1u << 15;
    const auto check_size = [&](uint32_t width, uint32_t height, const BagMessage& m) {
      if (width > kMaxSide || height > kMaxSide) {
        throw IoError(Where(m) + ": image size " + std::to_string(width) + "x" + std::to_string(height) +
                      " is implausible (sides up to " + std::to_string(kMaxSide) + ")");
      }
    };
    check_size(first_depth->width, first_depth->height, *depth.first);
    const cv::Size depth_size(int(first_depth->width), int(first_depth->height));
    cv::Size color_size;
    if (!color_topic_.empty() && topics_.at(color_topic_).first) {
      const BagMessage& m = *topics_.at(color_topic_).first;
      if (color_compressed_) {
        color_size = DecodeCompressed(*Instantiate<sensor_msgs::CompressedImage>(m), Where(m)).size();
      } else {
        const auto c = Instantiate<sensor_msgs::Image>(m);
        check_size(c->width, c->height, m);
        color_size = cv::Size(int(c->width), int(c->height));
      }
    }
    std::vector<std::string> notes;
    if (!options_.calibration.empty()) {
      calibration_ = ResolveCalibration(options_.calibration);
      calibration_source_ = "--calibration " + options_.calibration;
    } else if (!info_topic_.empty() && topics_.at(info_topic_).first) {
      const auto info = Instantiate<sensor_msgs::CameraInfo>(*topics_.at(info_topic_).first);
      calibration_.name = "CameraInfo " + info_topic_;
      calibration_.depth = IntrinsicsFromInfo(*info, &notes);
      if (!color_info_topic_.empty() && topics_.at(color_info_topic_).first) {
        const auto cinfo = Instantiate<sensor_msgs::CameraInfo>(*topics_.at(color_info_topic_).first);
        calibration_.color = IntrinsicsFromInfo(*cinfo, &notes);
        calibration_.name += " + " + color_info_topic_;
        notes.push_back("depth-to-colour extrinsics are not in CameraInfo; assuming identity "
                        "(pass --calibration for the real ones)");
      } else {
        // No colour CameraInfo: the colour image is taken as registered to depth (as the ROS drivers'
        // depth_registered topics are), its intrinsics the depth ones scaled to its size.
        calibration_.color = calibration_.depth;
        if (color_size.area() > 0 && color_size != depth_size) {
          const double sx = double(color_size.width) / depth_size.width;
          const double sy = double(color_size.height) / depth_size.height;
          calibration_.color.fx *= sx;
          calibration_.color.cx = (calibration_.color.cx + 0.5) * sx - 0.5;
          calibration_.color.fy *= sy;
          calibration_.color.cy = (calibration_.color.cy + 0.5) * sy - 0.5;
        }
        calibration_.color.width = color_size.area() > 0 ? color_size.width : depth_size.width;
        calibration_.color.height = color_size.area() > 0 ? color_size.height : depth_size.height;
        if (!color_topic_.empty()) {
          notes.push_back("no colour CameraInfo; colour assumed registered to depth (identity extrinsics, "
                          "depth intrinsics scaled to the colour size)");
        }
      }
      calibration_source_ = calibration_.name;
    } else if (const auto preset = PresetForDepthSize(depth_size)) {
      calibration_ = PresetCalibration(*preset);
      calibration_source_ = "assumed preset " + ToString(*preset);
      notes.push_back("no CameraInfo beside " + depth_topic_ + "; assuming preset " + ToString(*preset) +
                      " (pass --info-topic or --calibration)");
    } else {
      calibration_ = GenericCalibration(depth_size, color_size.area() > 0 ? color_size : depth_size, 0.001);
      calibration_source_ = "generic 60 degree field of view";
      notes.push_back("no CameraInfo and no preset for " + internal::SizeString(depth_size) +
                      "; using a generic 60 degree calibration (pass --calibration)");
    }
    calibration_.depth_unit_m = 0.001;  // every encoding is converted to millimetres
    if (color_size.area() > 0 && calibration_.color.size() != color_size && options_.calibration.empty()) {
      notes.push_back("colour CameraInfo says " + internal::SizeString(calibration_.color.size()) + " but " +
                      color_topic_ + " is " + internal::SizeString(color_size));
    }
    for (auto& n : notes) Warn(path_.string() + ": " + n);
    if (calibration_.depth.size() != depth_size) {
      throw IoError(path_.string() + ": depth frame 0 on " + depth_topic_ + " is " +
                    internal::SizeString(depth_size) + " but the calibration (" + calibration_source_ +
                    ") is for " + internal::SizeString(calibration_.depth.size()));
    }
    if (const auto problems = calibration_.Validate(); !problems.empty()) {
      throw IoError(path_.string() + ": calibration from " + calibration_source_ + " is invalid: " + Join(problems));
    }
  }

  void StartStream() {
    std::vector<std::string> topics{depth_topic_};
    if (!color_topic_.empty()) topics.push_back(color_topic_);
    if (bag_) {
      view_ = std::make_unique<rosbag::View>(*bag_, rosbag::TopicQuery(topics));
      it_ = view_->begin();
    } else {
      for (const auto& [id, c] : salvaged_->connections()) {
        if (std::find(topics.begin(), topics.end(), c.topic) != topics.end()) salvage_conns_[id] = c;
      }
    }
  }

  /// The next message of the selected topics, or nullopt at the end. \throws IoError.
  std::optional<BagMessage> NextMessage() {
    const int64_t index = messages_read_;
    if (bag_) {
      try {
        if (it_ == view_->end()) return std::nullopt;
        const rosbag::MessageInstance& mi = *it_;
        BagMessage m{mi.getTopic(), mi.getDataType(), ToUs(mi.getTime()), index, std::make_shared<const rosbag::MessageInstance>(mi), 0, 0};
        ++it_;
        ++messages_read_;
        return m;
      } catch (const std::exception& e) {
        throw IoError(path_.string() + " message " + std::to_string(index) + ": " + e.what());
      }
    }
    const auto& all = salvaged_->messages();
    while (salvage_pos_ < all.size()) {
      const auto& raw = all[salvage_pos_++];
      const auto c = salvage_conns_.find(raw.conn);
      if (c == salvage_conns_.end()) continue;
      ++messages_read_;
      return BagMessage{c->second.topic, c->second.datatype, raw.time_us, index, nullptr, raw.offset, raw.length};
    }
    if (!salvaged_->fault().empty()) {
      throw IoError(path_.string() + " is truncated or damaged after message " + std::to_string(index) +
                    " of the depth/colour topics: " + salvaged_->fault() +
                    "; the frames before it were delivered");
    }
    return std::nullopt;
  }

  void Pull() {
    try {
      std::optional<BagMessage> m = NextMessage();
      if (!m) {
        stream_ended_ = true;
        return;
      }
      Pending p;
      p.msg = std::move(*m);
      if (p.msg.topic == depth_topic_) {
        p.image = Instantiate<sensor_msgs::Image>(p.msg);
        p.stamp_us = p.image->header.stamp.isZero() ? p.msg.bag_time_us : ToUs(p.image->header.stamp);
        latest_depth_us_ = std::max(latest_depth_us_, p.stamp_us);
        pending_depth_.push_back(std::move(p));
      } else {
        ros::Time stamp;
        if (color_compressed_) {
          p.compressed = Instantiate<sensor_msgs::CompressedImage>(p.msg);
          stamp = p.compressed->header.stamp;
        } else {
          p.image = Instantiate<sensor_msgs::Image>(p.msg);
          stamp = p.image->header.stamp;
        }
        p.stamp_us = stamp.isZero() ? p.msg.bag_time_us : ToUs(stamp);
        latest_color_us_ = std::max(latest_color_us_, p.stamp_us);
        pending_color_.push_back(std::move(p));
      }
    } catch (const IoError& e) {
      // Frames already complete are still delivered; the fault is raised after them.
      fault_ = e.what();
      stream_ended_ = true;
    }
  }

  RgbdFrame Emit() {
    Pending d = std::move(pending_depth_.front());
    pending_depth_.pop_front();
    const int frame_index = frames_emitted_++;
    const std::string where = Where(d.msg) + ", frame " + std::to_string(frame_index);
    RgbdFrame f;
    f.index = frame_index;
    f.timestamp_us = d.stamp_us;
    f.depth_unit_m = calibration_.depth_unit_m;
    f.calibration = calibration_;
    f.depth = DecodeDepth(*d.image, where);
    if (f.depth.size() != calibration_.depth.size()) {
      throw IoError(where + ": depth is " + internal::SizeString(f.depth.size()) + ", expected " +
                    internal::SizeString(calibration_.depth.size()) + " like the first frame");
    }
    // Colour frames too old for this depth frame are too old for every later one as well.
    while (!pending_color_.empty() && pending_color_.front().stamp_us < d.stamp_us - options_.max_drift_us) {
      pending_color_.pop_front();
    }
    auto best = pending_color_.end();
    for (auto it = pending_color_.begin(); it != pending_color_.end(); ++it) {
      const int64_t drift = std::abs(it->stamp_us - d.stamp_us);
      if (drift <= options_.max_drift_us && (best == pending_color_.end() || drift < std::abs(best->stamp_us - d.stamp_us))) {
        best = it;
      }
    }
    if (best != pending_color_.end()) {
      const std::string cwhere = Where(best->msg) + ", colour of frame " + std::to_string(frame_index);
      f.color = color_compressed_ ? DecodeCompressed(*best->compressed, cwhere) : DecodeColor(*best->image, cwhere);
      f.color_timestamp_us = best->stamp_us;
      if (f.color.size() != calibration_.color.size()) {
        throw IoError(cwhere + ": colour is " + internal::SizeString(f.color.size()) + ", expected " +
                      internal::SizeString(calibration_.color.size()));
      }
      pending_color_.erase(pending_color_.begin(), best + 1);
    } else if (!color_topic_.empty() && unpaired_warnings_++ == 0) {
      Warn(where + ": no colour within " + std::to_string(options_.max_drift_us) +
           " us; frame delivered without colour (further such frames are not reported)");
    }
    return f;
  }

  fs::path path_;
  internal::BagReadOptions options_;
  std::unique_ptr<rosbag::Bag> bag_;
  std::unique_ptr<SalvagedBag> salvaged_;
  std::map<std::string, TopicEntry> topics_;
  std::string depth_topic_, color_topic_, info_topic_, color_info_topic_;
  bool color_compressed_ = false;
  RgbdCalibration calibration_;
  std::string calibration_source_;

  std::unique_ptr<rosbag::View> view_;
  rosbag::View::iterator it_;
  std::map<uint32_t, SalvagedBag::Connection> salvage_conns_;
  size_t salvage_pos_ = 0;
  int64_t messages_read_ = 0;

  std::deque<Pending> pending_depth_, pending_color_;
  int64_t latest_depth_us_ = std::numeric_limits<int64_t>::min();
  int64_t latest_color_us_ = std::numeric_limits<int64_t>::min();
  bool stream_ended_ = false;
  std::string fault_;
  int frames_emitted_ = 0;
  int unpaired_warnings_ = 0;
};

// ---- Writing --------------------------------------------------------------------------------

sensor_msgs::CameraInfo MakeInfo(const CameraIntrinsics& k, const std_msgs::Header& header) {
  sensor_msgs::CameraInfo info;
  info.header = header;
  info.width = uint32_t(k.width);
  info.height = uint32_t(k.height);
  info.distortion_model = "plumb_bob";
  info.D.assign(k.distortion.begin(), k.distortion.end());
  info.K = {k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1};
  info.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  info.P = {k.fx, 0, k.cx, 0, 0, k.fy, k.cy, 0, 0, 0, 1, 0};
  return info;
}

void FillImage(sensor_msgs::Image* msg, const cv::Mat& m, const std::string& encoding) {
  msg->height = uint32_t(m.rows);
  msg->width = uint32_t(m.cols);
  msg->encoding = encoding;
  msg->is_bigendian = HostIsBigEndian();
  msg->step = uint32_t(m.cols * m.elemSize());
  msg->data.resize(size_t(msg->step) * m.rows);
  for (int r = 0; r < m.rows; ++r) std::memcpy(msg->data.data() + size_t(r) * msg->step, m.ptr(r), msg->step);
}

}  // namespace

std::unique_ptr<internal::BagReader> internal::OpenBagReader(const fs::path& path, const BagReadOptions& options) {
  return std::make_unique<BagSource>(path, options);
}

void WriteBag(const fs::path& path, const std::vector<RgbdFrame>& frames, const BagWriterOptions& options) {
  if (options.depth_topic.empty()) throw InvalidArgument("WriteBag: depth_topic must not be empty");
  for (const RgbdFrame& f : frames) {
    internal::RequireType(f.depth, CV_16UC1, "WriteBag", "frame.depth");
    if (f.has_color()) internal::RequireType(f.color, CV_8UC3, "WriteBag", "frame.color");
    if (!(f.depth_unit_m > 0)) throw InvalidArgument("WriteBag: frame.depth_unit_m must be > 0");
  }
  try {
    rosbag::Bag bag;
    bag.open(path.string(), options.append ? rosbag::bagmode::Append : rosbag::bagmode::Write);
    if (options.lz4) bag.setCompression(rosbag::compression::LZ4);
    uint32_t seq = 0;
    for (const RgbdFrame& f : frames) {
      std_msgs::Header dh;
      dh.seq = seq;
      dh.stamp = FromUs(f.timestamp_us);
      dh.frame_id = options.depth_frame_id;
      sensor_msgs::Image depth;
      depth.header = dh;
      if (options.depth_encoding == BagDepthEncoding::k16UC1) {
        cv::Mat mm;
        f.depth.convertTo(mm, CV_16UC1, f.depth_unit_m / 0.001);
        FillImage(&depth, mm, "16UC1");
      } else {
        cv::Mat metres;
        f.depth.convertTo(metres, CV_32FC1, f.depth_unit_m);
        metres.setTo(std::numeric_limits<float>::quiet_NaN(), f.depth == 0);
        FillImage(&depth, metres, "32FC1");
      }
      bag.write(options.depth_topic, dh.stamp, depth);
      if (!options.depth_info_topic.empty()) {
        bag.write(options.depth_info_topic, dh.stamp, MakeInfo(f.calibration.depth, dh));
      }
      if (f.has_color() && !options.color_topic.empty()) {
        std_msgs::Header ch;
        ch.seq = seq;
        ch.stamp = FromUs(f.color_timestamp_us != 0 ? f.color_timestamp_us : f.timestamp_us);
        ch.frame_id = options.color_frame_id;
        if (options.color_encoding == BagColorEncoding::kBgr8 || options.color_encoding == BagColorEncoding::kRgb8) {
          sensor_msgs::Image color;
          color.header = ch;
          if (options.color_encoding == BagColorEncoding::kBgr8) {
            FillImage(&color, f.color, "bgr8");
          } else {
            cv::Mat rgb;
            cv::cvtColor(f.color, rgb, cv::COLOR_BGR2RGB);
            FillImage(&color, rgb, "rgb8");
          }
          bag.write(options.color_topic, ch.stamp, color);
        } else {
          const bool jpeg = options.color_encoding == BagColorEncoding::kJpeg;
          sensor_msgs::CompressedImage color;
          color.header = ch;
          color.format = jpeg ? "bgr8; jpeg compressed bgr8" : "bgr8; png compressed bgr8";
          if (!cv::imencode(jpeg ? ".jpg" : ".png", f.color, color.data)) {
            throw IoError("WriteBag " + path.string() + ": cannot encode the colour of frame " + std::to_string(f.index));
          }
          bag.write(options.color_topic, ch.stamp, color);
        }
        if (!options.color_info_topic.empty()) {
          bag.write(options.color_info_topic, ch.stamp, MakeInfo(f.calibration.color, ch));
        }
      }
      ++seq;
    }
    bag.close();
  } catch (const rosbag::BagException& e) {
    throw IoError("cannot write ROS bag " + path.string() + ": " + e.what());
  }
}

#endif  // RGBDHAND_HAVE_ROSBAG

}  // namespace rgbdhand
