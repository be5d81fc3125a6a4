#include "rgbdhand/recording.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <unordered_map>
#include <unordered_set>
#include <system_error>

#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include "internal/check.h"
#include "rgbdhand/calibration_io.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"

namespace rgbdhand {

namespace fs = std::filesystem;

std::string ToString(RecordingLayout layout) {
  switch (layout) {
    case RecordingLayout::kTum: return "tum";
    case RecordingLayout::kPairFolder: return "pair_folder";
    case RecordingLayout::kSinglePair: return "single_pair";
  }
  return "unknown";
}

namespace {

constexpr double kTumDepthUnitM = 1.0 / 5000.0;

struct ListEntry {
  int64_t t_us;
  fs::path file;
};

bool IsImageFile(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e == ".png" || e == ".jpg" || e == ".jpeg" || e == ".pgm" || e == ".ppm" || e == ".tif" ||
         e == ".tiff" || e == ".bmp";
}

std::string Trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

/// Parses seconds ("1305031102.160407") into microseconds without going through a double.
std::optional<int64_t> ParseSecondsToUs(const std::string& token) {
  if (token.empty()) return std::nullopt;
  const size_t dot = token.find('.');
  const std::string whole = token.substr(0, dot);
  std::string frac = dot == std::string::npos ? "" : token.substr(dot + 1);
  int64_t seconds = 0;
  if (whole.empty()) return std::nullopt;
  auto [p, ec] = std::from_chars(whole.data(), whole.data() + whole.size(), seconds);
  if (ec != std::errc() || p != whole.data() + whole.size() || seconds < 0) return std::nullopt;
  if (seconds > 9'000'000'000'000LL) return std::nullopt;
  for (char ch : frac) {
    if (ch < '0' || ch > '9') return std::nullopt;
  }
  // Round the fraction to microseconds.
  int64_t us = 0;
  for (int i = 0; i < 6; ++i) us = us * 10 + (i < int(frac.size()) ? frac[i] - '0' : 0);
  if (frac.size() > 6 && frac[6] >= '5') ++us;
  return seconds * 1'000'000 + us;
}

std::string FormatSeconds(int64_t us) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%lld.%06lld", static_cast<long long>(us / 1'000'000),
                static_cast<long long>(us % 1'000'000));
  return buf;
}

/// Which files exist, from one directory listing per folder instead of one stat() per listed file:
/// opening a list of 100000 frames (or a million missing ones) takes milliseconds.
class FolderListing {
 public:
  bool Contains(const fs::path& file) {
    const std::string folder = file.parent_path().string();
    auto it = names_.find(folder);
    if (it == names_.end()) {
      std::unordered_set<std::string> names;
      std::error_code ec;
      for (fs::directory_iterator d(folder.empty() ? "." : folder, ec), end; !ec && d != end; d.increment(ec)) {
        names.insert(d->path().filename().string());
      }
      it = names_.emplace(folder, std::move(names)).first;
    }
    return it->second.contains(file.filename().string());
  }

 private:
  std::unordered_map<std::string, std::unordered_set<std::string>> names_;
};

/// Reads a TUM list ("timestamp path" lines, '#' comments). Paths are relative to `dir`.
std::vector<ListEntry> ReadTumList(const fs::path& dir, const std::string& name) {
  const fs::path list_path = dir / name;
  const std::string text = ReadTextFile(list_path);
  std::vector<ListEntry> entries;
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  int64_t listed = 0, missing = 0;
  std::string first_missing;
  FolderListing listing;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = Trim(line);
    if (t.empty() || t[0] == '#') continue;
    std::istringstream fields(t);
    std::string stamp, file, extra;
    fields >> stamp >> file;
    const auto us = ParseSecondsToUs(stamp);
    if (!us || file.empty() || (fields >> extra)) {
      throw IoError(list_path.string() + " line " + std::to_string(line_no) +
                    ": expected 'timestamp path' (seconds, then a file), got '" + t + "'");
    }
    // A listed file that is not there means a truncated or moved recording. Each file is checked as
    // its line is read and missing ones are only counted, so a list of a million missing files costs
    // no memory before it is refused with one message.
    fs::path path = dir / file;
    ++listed;
    if (!listing.Contains(path)) {
      if (missing++ == 0) first_missing = path.string() + " (line " + std::to_string(line_no) + ")";
      continue;
    }
    if (missing == 0) entries.push_back({*us, std::move(path)});
  }
  if (missing > 0) {
    throw IoError(list_path.string() + " lists " + std::to_string(listed) + " files of which " +
                  std::to_string(missing) + " do not exist (first: " + first_missing +
                  "); the recording is truncated or was moved");
  }
  std::stable_sort(entries.begin(), entries.end(),
                   [](const ListEntry& a, const ListEntry& b) { return a.t_us < b.t_us; });
  return entries;
}

/// Sorts stems naturally: numeric stems by value, others lexicographically after them.
bool StemLess(const std::string& a, const std::string& b) {
  const auto num = [](const std::string& s) -> std::optional<long long> {
    if (s.empty() || s.size() > 18) return std::nullopt;
    long long v = 0;
    auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || p != s.data() + s.size()) return std::nullopt;
    return v;
  };
  const auto na = num(a), nb = num(b);
  if (na && nb) return *na != *nb ? *na < *nb : a < b;
  if (na != nb) return bool(na);
  return a < b;
}

std::map<std::string, fs::path> ImagesByStem(const fs::path& dir, const std::string& suffix) {
  std::map<std::string, fs::path> out;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || !IsImageFile(e.path())) continue;
    std::string stem = e.path().stem().string();
    if (!suffix.empty()) {
      if (stem.size() <= suffix.size() || stem.compare(stem.size() - suffix.size(), suffix.size(), suffix) != 0) {
        continue;
      }
      stem.resize(stem.size() - suffix.size());
    }
    out[stem] = e.path();
  }
  return out;
}

}  // namespace

RecordingReader RecordingReader::Open(const fs::path& path, const RecordingOptions& options) {
  if (options.max_drift_us < 0) throw InvalidArgument("max drift must be >= 0");
  if (!(options.frame_interval_us > 0)) throw InvalidArgument("frame interval must be > 0");
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError("input " + path.string() + ": no such file or folder");

  RecordingReader reader;
  RecordingInfo& info = reader.info_;
  info.path = path;
  double default_unit_m = 0.001;
  std::optional<RgbdCalibration> own_calibration;
  std::string own_calibration_source;

  if (fs::is_directory(path, ec)) {
    if (fs::exists(path / "calibration.yml", ec)) {
      own_calibration = ReadCalibration(path / "calibration.yml");
      own_calibration_source = "calibration.yml";
    }
    if (fs::exists(path / "depth.txt", ec)) {
      info.layout = RecordingLayout::kTum;
      default_unit_m = kTumDepthUnitM;
      const std::vector<ListEntry> depth = ReadTumList(path, "depth.txt");
      std::vector<ListEntry> color;
      if (fs::exists(path / "rgb.txt", ec)) color = ReadTumList(path, "rgb.txt");
      info.depth_entries = int(depth.size());
      info.color_entries = int(color.size());
      if (color.empty()) {
        for (const auto& d : depth) reader.entries_.push_back({d.t_us, d.t_us, d.file, {}});
      } else {
        std::vector<int64_t> dt, ct;
        for (const auto& d : depth) dt.push_back(d.t_us);
        for (const auto& c : color) ct.push_back(c.t_us);
        info.pairing = PairByTimestamp(dt, ct, {.max_drift_us = options.max_drift_us});
        for (const auto& p : info.pairing.pairs) {
          reader.entries_.push_back({depth[p.depth_index].t_us, color[p.color_index].t_us,
                                     depth[p.depth_index].file, color[p.color_index].file});
        }
      }
      if (fs::exists(path / "groundtruth.jsonl", ec)) {
        // Ground truth has one line per depth.txt entry, in depth.txt order.
        std::istringstream in(ReadTextFile(path / "groundtruth.jsonl"));
        std::string line;
        std::map<std::string, std::string> by_depth_file;
        std::vector<std::string> lines;
        while (std::getline(in, line)) {
          if (!Trim(line).empty()) lines.push_back(line);
        }
        if (lines.size() != depth.size()) {
          throw IoError((path / "groundtruth.jsonl").string() + " has " + std::to_string(lines.size()) +
                        " lines for " + std::to_string(depth.size()) + " depth frames");
        }
        for (size_t i = 0; i < depth.size(); ++i) by_depth_file[depth[i].file.string()] = lines[i];
        for (const auto& e : reader.entries_) reader.ground_truth_.push_back(by_depth_file[e.depth_file.string()]);
        info.has_ground_truth = true;
      }
    } else {
      info.layout = RecordingLayout::kPairFolder;
      std::map<std::string, fs::path> depth, color;
      if (fs::is_directory(path / "depth", ec)) {
        depth = ImagesByStem(path / "depth", "");
        for (const char* name : {"color", "colour", "rgb"}) {
          if (fs::is_directory(path / name, ec)) {
            color = ImagesByStem(path / name, "");
            break;
          }
        }
      } else {
        depth = ImagesByStem(path, "_depth");
        color = ImagesByStem(path, "_color");
        if (color.empty()) color = ImagesByStem(path, "_rgb");
      }
      if (depth.empty()) {
        throw IoError("input " + path.string() +
                      " is not a recording: no depth.txt (TUM layout), no depth/ folder and no "
                      "NAME_depth.png files (see docs/formats.md)");
      }
      std::vector<std::string> stems;
      for (const auto& [stem, file] : depth) stems.push_back(stem);
      std::sort(stems.begin(), stems.end(), StemLess);
      info.depth_entries = int(depth.size());
      info.color_entries = int(color.size());
      int paired = 0;
      for (size_t i = 0; i < stems.size(); ++i) {
        const int64_t t = llround(double(i) * options.frame_interval_us);
        const auto it = color.find(stems[i]);
        if (!color.empty() && it == color.end()) {
          ++info.pairing.unpaired_depth;
          continue;
        }
        fs::path color_file = it != color.end() ? it->second : fs::path();
        if (!color_file.empty()) info.pairing.pairs.push_back({int(i), paired++, 0});
        reader.entries_.push_back({t, t, depth[stems[i]], color_file});
      }
      info.pairing.unpaired_color = int(color.size()) - paired;
    }
  } else {
    info.layout = RecordingLayout::kSinglePair;
    info.depth_entries = 1;
    if (!options.color_path.empty()) {
      if (!fs::is_regular_file(options.color_path, ec)) {
        throw IoError("colour image " + options.color_path.string() + ": no such file");
      }
      info.color_entries = 1;
      info.pairing.pairs.push_back({0, 0, 0});
    }
    reader.entries_.push_back({0, 0, path, options.color_path});
    const fs::path beside = path.parent_path() / "calibration.yml";
    if (fs::exists(beside, ec)) {
      own_calibration = ReadCalibration(beside);
      own_calibration_source = beside.string();
    }
  }
  if (!options.color_path.empty() && info.layout != RecordingLayout::kSinglePair) {
    throw InvalidArgument("a colour image (--color) can only be given with a single depth image input");
  }

  info.frame_count = int(reader.entries_.size());
  if (info.frame_count == 0) {
    throw IoError("input " + path.string() + ": no frame could be paired (" +
                  std::to_string(info.depth_entries) + " depth, " + std::to_string(info.color_entries) +
                  " colour images; max drift " + std::to_string(options.max_drift_us / 1000.0) + " ms)");
  }
  for (const auto& e : reader.entries_) info.has_color = info.has_color || !e.color_file.empty();

  // Sizes from the first frame.
  const Entry& first = reader.entries_.front();
  const cv::Mat depth0 = ReadDepthImage(first.depth_file);
  info.depth_size = depth0.size();
  if (!first.color_file.empty()) info.color_size = ReadColorImage(first.color_file).size();

  // Calibration: --calibration, else the recording's own, else a preset by depth size.
  if (!options.calibration.empty()) {
    info.calibration = ResolveCalibration(options.calibration);
    info.calibration_source = "--calibration " + options.calibration;
  } else if (own_calibration) {
    info.calibration = *own_calibration;
    info.calibration_source = own_calibration_source;
  } else if (auto preset = PresetForDepthSize(info.depth_size)) {
    info.calibration = PresetCalibration(*preset);
    info.calibration_source = "assumed preset " + ToString(*preset) + " (depth " +
                              internal::SizeString(info.depth_size) + ")";
    if (info.layout == RecordingLayout::kTum) {
      info.calibration.depth_unit_m = default_unit_m;
      info.calibration_source += ", TUM depth unit 1/5000 m";
    }
    const cv::Size preset_color = info.calibration.color.size();
    if (info.has_color && info.color_size != preset_color) {
      // A preset camera recorded at another colour resolution (e.g. Kinect v2 at 960x540): scale
      // the colour intrinsics when the aspect ratio matches, else fall back to a generic model.
      if (info.color_size.width * preset_color.height == info.color_size.height * preset_color.width) {
        const double s = double(info.color_size.width) / preset_color.width;
        CameraIntrinsics& k = info.calibration.color;
        k.fx *= s;
        k.fy *= s;
        k.cx = (k.cx + 0.5) * s - 0.5;
        k.cy = (k.cy + 0.5) * s - 0.5;
        k.width = info.color_size.width;
        k.height = info.color_size.height;
        info.calibration_source += ", colour intrinsics scaled to " + internal::SizeString(info.color_size);
      } else {
        info.calibration.color = GenericCalibration(info.color_size, info.color_size, 1).color;
        info.calibration.depth_to_color = {};
        info.calibration_source += ", generic colour camera for " + internal::SizeString(info.color_size);
      }
    }
  } else {
    info.calibration = GenericCalibration(info.depth_size, info.color_size, default_unit_m);
    info.calibration_source = "assumed generic 60-degree camera (no preset for depth " +
                              internal::SizeString(info.depth_size) + "; pass --calibration FILE)";
  }
  const std::string cal_name = "calibration (" + info.calibration_source + ")";
  try {
    ThrowIfInvalid(info.calibration.Validate(), cal_name);
  } catch (const InvalidArgument& e) {
    throw IoError(e.what());
  }
  if (info.depth_size != info.calibration.depth.size()) {
    throw IoError("depth image " + first.depth_file.string() + " is " +
                          internal::SizeString(info.depth_size) + " but the " + cal_name + " says " +
                          internal::SizeString(info.calibration.depth.size()));
  }
  if (info.has_color && info.color_size != info.calibration.color.size()) {
    throw IoError("colour image " + first.color_file.string() + " is " +
                          internal::SizeString(info.color_size) + " but the " + cal_name + " says " +
                          internal::SizeString(info.calibration.color.size()));
  }
  info.first_timestamp_us = reader.entries_.front().depth_us;
  info.last_timestamp_us = reader.entries_.back().depth_us;
  if (info.frame_count > 1 && info.last_timestamp_us > info.first_timestamp_us) {
    info.rate_hz = (info.frame_count - 1) * 1e6 / double(info.last_timestamp_us - info.first_timestamp_us);
  }
  return reader;
}

RgbdFrame RecordingReader::Read(int index) const {
  if (index < 0 || index >= size()) {
    throw InvalidArgument("frame " + std::to_string(index) + " is out of range (the recording has " +
                          std::to_string(size()) + " frames)");
  }
  const Entry& e = entries_[index];
  RgbdFrame frame;
  frame.depth = ReadDepthImage(e.depth_file);
  if (frame.depth.size() != info_.depth_size) {
    throw IoError("depth image " + e.depth_file.string() + " is " + internal::SizeString(frame.depth.size()) +
                  " but the recording's depth frames are " + internal::SizeString(info_.depth_size));
  }
  if (!e.color_file.empty()) {
    frame.color = ReadColorImage(e.color_file);
    if (frame.color.size() != info_.calibration.color.size()) {
      throw IoError("colour image " + e.color_file.string() + " is " +
                    internal::SizeString(frame.color.size()) + " but the recording's colour frames are " +
                    internal::SizeString(info_.calibration.color.size()));
    }
  }
  frame.depth_unit_m = info_.calibration.depth_unit_m;
  frame.timestamp_us = e.depth_us;
  frame.color_timestamp_us = e.color_us;
  frame.index = index;
  frame.calibration = info_.calibration;
  return frame;
}

std::optional<std::string> RecordingReader::GroundTruth(int index) const {
  if (index < 0 || index >= int(ground_truth_.size())) return std::nullopt;
  return ground_truth_[index];
}

// ---- Writer -------------------------------------------------------------------------------------

RecordingWriter::RecordingWriter(const fs::path& dir, const RgbdCalibration& calibration,
                                 const RecordingWriterOptions& options)
    : dir_(dir), calibration_(calibration), options_(options) {
  ThrowIfInvalid(calibration.Validate(), "RecordingWriter: calibration");
  if (options.color_extension != ".png" && options.color_extension != ".jpg") {
    throw InvalidArgument("RecordingWriter: color_extension must be .png or .jpg (got '" +
                          options.color_extension + "')");
  }
  std::error_code ec;
  if (fs::exists(dir_, ec) && !options.overwrite) {
    throw IoError("output " + dir_.string() + " already exists (choose another name or pass --overwrite)");
  }
  const fs::path parent = dir_.has_parent_path() ? dir_.parent_path() : fs::path(".");
  if (!fs::is_directory(parent, ec)) {
    fs::create_directories(parent, ec);
    if (ec) throw IoError("cannot create output folder " + parent.string() + ": " + ec.message());
  }
  std::string name = dir_.filename().string();
  if (name.empty() || name == "." || name == "..") name = "recording";
  tmp_dir_ = parent / ("." + name + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(tmp_dir_, ec);
  if (!fs::create_directory(tmp_dir_, ec) || !fs::create_directory(tmp_dir_ / "depth", ec) ||
      !fs::create_directory(tmp_dir_ / "rgb", ec)) {
    throw IoError("cannot write into " + parent.string() + ": " + (ec ? ec.message() : "permission denied"));
  }
  rgb_list_ = "# colour images\n# written by rgbdhand\n# timestamp filename\n";
  depth_list_ = "# depth images\n# written by rgbdhand\n# timestamp filename\n";
}

RecordingWriter::~RecordingWriter() {
  if (!closed_) {
    std::error_code ec;
    fs::remove_all(tmp_dir_, ec);
  }
}

namespace {
void WriteInto(const fs::path& path, const cv::Mat& image) {
  bool ok = false;
  try {
    ok = cv::imwrite(path.string(), image);
  } catch (const cv::Exception& e) {
    throw IoError("cannot write " + path.string() + ": " + e.err);
  }
  if (!ok) throw IoError("cannot write " + path.string() + " (disk full or unwritable folder?)");
}

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw IoError("cannot write " + path.string());
}
}  // namespace

void RecordingWriter::Write(const RgbdFrame& frame, const std::string& ground_truth_json) {
  if (closed_) throw InvalidArgument("RecordingWriter::Write: the writer is closed");
  internal::RequireType(frame.depth, CV_16UC1, "RecordingWriter::Write", "frame.depth");
  internal::RequireSize(frame.depth, calibration_.depth.size(), "RecordingWriter::Write", "frame.depth",
                        "the calibration's depth size");
  if (!frame.color.empty()) {
    internal::RequireType(frame.color, CV_8UC3, "RecordingWriter::Write", "frame.color");
    internal::RequireSize(frame.color, calibration_.color.size(), "RecordingWriter::Write", "frame.color",
                          "the calibration's colour size");
  }
  if (frame.timestamp_us < 0 || frame.color_timestamp_us < 0) {
    throw InvalidArgument("RecordingWriter::Write: timestamps must be >= 0");
  }
  if (ground_truth_json.find('\n') != std::string::npos) {
    throw InvalidArgument("RecordingWriter::Write: ground truth must be one line of JSON");
  }
  char name[32];
  std::snprintf(name, sizeof name, "%06d", frames_written_);
  const std::string depth_rel = std::string("depth/") + name + ".png";
  WriteInto(tmp_dir_ / depth_rel, frame.depth);
  depth_list_ += FormatSeconds(frame.timestamp_us) + " " + depth_rel + "\n";
  if (!frame.color.empty()) {
    const std::string rgb_rel = std::string("rgb/") + name + options_.color_extension;
    WriteInto(tmp_dir_ / rgb_rel, frame.color);
    rgb_list_ += FormatSeconds(frame.color_timestamp_us) + " " + rgb_rel + "\n";
    any_color_ = true;
  }
  ground_truth_ += (ground_truth_json.empty() ? std::string("{}") : ground_truth_json) + "\n";
  any_ground_truth_ = any_ground_truth_ || !ground_truth_json.empty();
  ++frames_written_;
}

void RecordingWriter::WriteExtraImage(const fs::path& relative_path, const cv::Mat& image) {
  if (closed_) throw InvalidArgument("RecordingWriter::WriteExtraImage: the writer is closed");
  if (relative_path.is_absolute() || relative_path.empty()) {
    throw InvalidArgument("RecordingWriter::WriteExtraImage: path must be relative (got '" +
                          relative_path.string() + "')");
  }
  for (const auto& part : relative_path) {
    if (part == "..") throw InvalidArgument("RecordingWriter::WriteExtraImage: path must stay inside the recording");
  }
  const fs::path target = tmp_dir_ / relative_path;
  std::error_code ec;
  fs::create_directories(target.parent_path(), ec);
  if (ec) throw IoError("cannot create " + target.parent_path().string() + ": " + ec.message());
  WriteInto(target, image);
}

void RecordingWriter::Close() {
  if (closed_) return;
  if (frames_written_ == 0) throw InvalidArgument("RecordingWriter::Close: no frame was written");
  WriteText(tmp_dir_ / "depth.txt", depth_list_);
  if (any_color_) {
    WriteText(tmp_dir_ / "rgb.txt", rgb_list_);
  }
  WriteText(tmp_dir_ / "calibration.yml", CalibrationToYaml(calibration_));
  if (any_ground_truth_) WriteText(tmp_dir_ / "groundtruth.jsonl", ground_truth_);
  std::error_code ec;
  fs::path old;
  if (fs::exists(dir_, ec)) {
    old = dir_.parent_path() / ("." + dir_.filename().string() + ".old-" + std::to_string(::getpid()));
    fs::remove_all(old, ec);
    fs::rename(dir_, old, ec);
    if (ec) throw IoError("cannot replace " + dir_.string() + ": " + ec.message());
  }
  fs::rename(tmp_dir_, dir_, ec);
  if (ec) throw IoError("cannot move the recording into place at " + dir_.string() + ": " + ec.message());
  if (!old.empty()) fs::remove_all(old, ec);
  closed_ = true;
}

}  // namespace rgbdhand
