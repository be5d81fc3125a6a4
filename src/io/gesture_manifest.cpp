#include "rgbdhand/gesture_manifest.h"

#include <algorithm>
#include <array>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/camera.h"
#include "io/csv.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"

namespace rgbdhand {

namespace fs = std::filesystem;

namespace {

constexpr std::array<const char*, 7> kColumns = {"id", "subject", "label", "color", "depth", "hand_crop",
                                                 "depth_unit_m"};
/// Kinect v1 depth focal length (pixels at 640x480), the camera of the ASL recordings.
constexpr double kKinect1FocalPx = 575.8;

std::string Where(const fs::path& manifest, int line) {
  return "gesture manifest " + manifest.string() + (line > 0 ? ":" + std::to_string(line) : std::string());
}

cv::Mat Decode(const fs::path& path, const char* what, const std::string& id) {
  if (path.empty()) throw IoError("gesture sample " + id + ": has no " + what);
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw IoError("gesture sample " + id + ": " + what + " " + path.string() + ": no such file");
  }
  return ReadImage(path, "gesture sample " + id + ": " + what);  // size limits checked before decoding
}

cv::Mat ToGrey8(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat grey;
  cv::cvtColor(image, grey, image.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  return grey;
}

}  // namespace

std::vector<GestureSample> ReadGestureManifest(const fs::path& manifest) {
  std::vector<GestureSample> out;
  std::map<std::string, int> column;  // name -> cell index
  std::set<std::string> ids;
  size_t header_cells = 0;
  const fs::path base = manifest.parent_path();
  bool header = true;
  for (const internal::CsvRow& row : internal::ReadCsvRows(manifest)) {
    const int line_no = row.line;
    const std::string& line = row.text;
    const std::vector<std::string>& cells = row.cells;
    if (header) {
      for (size_t i = 0; i < cells.size(); ++i) column[cells[i]] = static_cast<int>(i);
      for (const char* name : kColumns) {
        if (!column.count(name)) {
          throw IoError(Where(manifest, line_no) + ": the header lacks the column '" + name +
                        "' (expected id,subject,label,color,depth,hand_crop,depth_unit_m; got '" + line + "')");
        }
      }
      header_cells = cells.size();
      header = false;
      continue;
    }
    if (cells.size() != header_cells) {
      throw IoError(Where(manifest, line_no) + ": expected " + std::to_string(header_cells) + " cells (got " +
                    std::to_string(cells.size()) + " in '" + line + "')");
    }
    const auto cell = [&](const char* name) { return cells[static_cast<size_t>(column.at(name))]; };
    GestureSample s;
    s.id = cell("id");
    s.subject = cell("subject");
    s.label = cell("label");
    s.line = line_no;
    if (s.id.empty()) throw IoError(Where(manifest, line_no) + ": empty id");
    if (s.label.empty()) throw IoError(Where(manifest, line_no) + ": sample " + s.id + " has no label");
    if (!ids.insert(s.id).second) throw IoError(Where(manifest, line_no) + ": duplicate id " + s.id);
    const auto path = [&](const char* name) { return cell(name).empty() ? fs::path() : base / cell(name); };
    s.color = path("color");
    s.depth = path("depth");
    s.hand_crop = path("hand_crop");
    const std::string unit = cell("depth_unit_m");
    if (unit == "relative") {
      s.depth_unit_m = 0;
    } else if (!unit.empty()) {
      char* end = nullptr;
      s.depth_unit_m = std::strtod(unit.c_str(), &end);
      if (end == unit.c_str() || *end != '\0' || !(s.depth_unit_m > 0) || s.depth_unit_m > 1) {
        throw IoError(Where(manifest, line_no) + ": depth_unit_m must be a number of metres in (0, 1] or "
                      "'relative' (got '" + unit + "')");
      }
    } else if (!s.depth.empty()) {
      throw IoError(Where(manifest, line_no) + ": sample " + s.id + " has depth but no depth_unit_m");
    }
    out.push_back(std::move(s));
  }
  if (header) throw IoError(Where(manifest, 0) + ": empty file (no header)");
  if (out.empty()) throw IoError(Where(manifest, 0) + ": no samples listed");
  return out;
}

RgbdFrame ReadGestureFrame(const GestureSample& sample) {
  cv::Mat raw = Decode(sample.depth, "depth", sample.id);
  if (raw.channels() != 1) raw = ToGrey8(raw);
  RgbdFrame frame;
  if (raw.depth() == CV_8U) {
    // Relative 8-bit depth: 0..254 -> 1..255, the saturated 255 (far speckle) -> 0 = invalid.
    frame.depth.create(raw.size(), CV_16UC1);
    for (int r = 0; r < raw.rows; ++r) {
      const uint8_t* src = raw.ptr<uint8_t>(r);
      uint16_t* dst = frame.depth.ptr<uint16_t>(r);
      for (int c = 0; c < raw.cols; ++c) dst[c] = src[c] == 255 ? 0 : static_cast<uint16_t>(src[c] + 1);
    }
  } else if (raw.depth() == CV_16U) {
    frame.depth = raw;
  } else {
    throw IoError("gesture sample " + sample.id + ": depth " + sample.depth.string() +
                  " must be an 8- or 16-bit single-channel image");
  }
  frame.depth_unit_m = sample.depth_unit_m;
  const cv::Size size = frame.depth.size();
  RgbdCalibration calib = GenericCalibration(size, size, sample.depth_unit_m > 0 ? sample.depth_unit_m : 0.001);
  if (sample.depth_unit_m > 0 && size.width < 320 && size.height < 240) {
    calib.name = "kinect_v1_crop";
    for (CameraIntrinsics* k : {&calib.depth, &calib.color}) {
      k->fx = k->fy = kKinect1FocalPx;
    }
  }
  calib.depth_unit_m = sample.depth_unit_m;
  frame.calibration = calib;
  if (!sample.color.empty()) {
    cv::Mat color = ReadColorImage(sample.color);
    if (color.size() == size) frame.color = color;
  }
  return frame;
}

cv::Mat ReadGestureCrop(const GestureSample& sample, int threshold) {
  cv::Mat raw = Decode(sample.hand_crop, "hand_crop", sample.id);
  if (raw.depth() == CV_16U) raw.convertTo(raw, CV_8U, 1.0 / 257.0);
  if (raw.depth() != CV_8U) {
    throw IoError("gesture sample " + sample.id + ": hand_crop " + sample.hand_crop.string() + " must be 8-bit");
  }
  cv::Mat grey = ToGrey8(raw);
  cv::Mat mask;
  cv::threshold(grey, mask, std::clamp(threshold, 0, 254), 255, cv::THRESH_BINARY);
  return mask;
}

}  // namespace rgbdhand
