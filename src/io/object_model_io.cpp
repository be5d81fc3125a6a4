// Object model files: cv::FileStorage YAML (or JSON by extension) without base64 (issue 9).

#include "rgbdhand/object_model_io.h"

#include <cmath>
#include <cstdlib>
#include <map>
#include <type_traits>
#include <fstream>

#include "io/csv.h"
#include "io/file_storage_check.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"

namespace rgbdhand {
namespace {

constexpr const char* kFormat = "rgbdhand-object-model";
constexpr int kVersion = 1;

template <typename T>
void Get(const cv::FileNode& n, const char* key, T& v) {
  const cv::FileNode x = n[key];
  if (!x.empty()) x >> v;
}

void GetBool(const cv::FileNode& n, const char* key, bool& v) {
  int i = v ? 1 : 0;
  Get(n, key, i);
  v = i != 0;
}

/// Writes a params struct as a map of its fields (ForEachField; booleans as 0/1).
template <class P>
void WriteParams(cv::FileStorage& fs, const char* key, const P& p) {
  fs << key << "{";
  ForEachField(p, [&](const char* name, const auto& v) {
    if constexpr (std::is_same_v<std::decay_t<decltype(v)>, bool>) {
      fs << name << int(v);
    } else {
      fs << name << v;
    }
  });
  fs << "}";
}

/// Reads the fields a map has (ForEachField); absent ones keep their values in `p`.
template <class P>
P ReadParams(const cv::FileNode& n, P p) {
  ForEachField(p, [&](const char* name, auto& v) {
    if constexpr (std::is_same_v<std::decay_t<decltype(v)>, bool>) {
      GetBool(n, name, v);
    } else {
      Get(n, name, v);
    }
  });
  return p;
}

}  // namespace

void SaveObjectModel(const std::filesystem::path& path, const ObjectModel& m) {
  ThrowIfInvalid(m.Validate(), "SaveObjectModel: model");
  const bool json = path.extension() == ".json";
  cv::FileStorage fs(json ? ".json" : ".yml",
                     cv::FileStorage::WRITE | cv::FileStorage::MEMORY);  // no base64: see file_storage_check.h
  fs << "format" << kFormat;
  fs << "version" << kVersion;
  fs << "labels" << m.labels;
  fs << "training_samples" << m.training_samples;
  fs << "training_accuracy" << (std::isfinite(m.training_accuracy) ? m.training_accuracy : -1.0);
  WriteParams(fs, "features", m.features);
  WriteParams(fs, "segment", m.segment);
  fs << "feature_mean" << cv::Mat(m.feature_mean).t();
  fs << "feature_scale" << cv::Mat(m.feature_scale).t();
  fs << "svm_weights" << m.svm_weights;
  fs << "svm_bias" << m.svm_bias;
  const std::string text = fs.releaseAndGetString();
  WriteFileAtomically(path, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out) throw IoError("cannot write object model " + path.string());
  });
}

ObjectModel LoadObjectModel(const std::filesystem::path& path) {
  const std::string where = "object model " + path.string();
  const std::string text = ReadTextFile(path);
  if (const std::string problem = internal::FileStorageTextProblem(text); !problem.empty())
    throw IoError(where + ": not a YAML/JSON model file (" + problem + ")");
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  } catch (const std::exception& e) {
    // cv::Exception, and std::length_error and the like on malformed text (issue 10).
    throw IoError(where + ": not a YAML/JSON model file (" + e.what() + ")");
  }
  if (!fs.isOpened()) throw IoError(where + ": not a YAML/JSON model file");
  ObjectModel m;
  try {
    if (!fs.root().isMap()) throw IoError(where + ": not an object model (the file is not a map of fields)");
    std::string format;
    int version = 0;
    Get(fs.root(), "format", format);
    Get(fs.root(), "version", version);
    if (format != kFormat) throw IoError(where + ": not an object model (format '" + format + "')");
    if (version != kVersion) throw IoError(where + ": unsupported version " + std::to_string(version));
    const cv::FileNode labels = fs["labels"];
    if (!labels.isSeq()) throw IoError(where + ": labels must be a list");
    for (const cv::FileNode& l : labels) {
      if (!l.isString()) throw IoError(where + ": labels must be strings");
      m.labels.push_back(l.string());
    }
    Get(fs.root(), "training_samples", m.training_samples);
    double acc = -1;
    Get(fs.root(), "training_accuracy", acc);
    m.training_accuracy = acc >= 0 ? acc : kNaN;
    if (!fs["features"].isMap() || !fs["segment"].isMap())
      throw IoError(where + ": features and segment must be maps of parameters");
    // Fields added after the first model files (2026-12-21) are off when absent, so that older
    // models keep the features and segmentation they were trained with.
    ObjectFeatureParams features;
    features.shape = false;
    features.mirror = false;
    features.color_channel = false;
    features.color_match_channel = false;
    ObjectSegmentParams segment;
    segment.attach_gap_px = 0;
    segment.strict_grow_step_m = 0;
    m.features = ReadParams(fs["features"], features);
    m.segment = ReadParams(fs["segment"], segment);
    cv::Mat mean, scale;
    fs["feature_mean"] >> mean;
    fs["feature_scale"] >> scale;
    if (mean.type() != CV_32FC1 || scale.type() != CV_32FC1)
      throw IoError(where + ": feature_mean and feature_scale must be float rows");
    m.feature_mean.assign(mean.ptr<float>(), mean.ptr<float>() + mean.total());
    m.feature_scale.assign(scale.ptr<float>(), scale.ptr<float>() + scale.total());
    fs["svm_weights"] >> m.svm_weights;
    fs["svm_bias"] >> m.svm_bias;
  } catch (const IoError&) {
    throw;
  } catch (const std::exception& e) {
    throw IoError(where + ": " + e.what());
  }
  if (const std::vector<std::string> problems = m.Validate(); !problems.empty()) {
    std::string msg = where + ": invalid model: " + problems.front();
    for (size_t i = 1; i < problems.size(); ++i) msg += "; " + problems[i];
    throw IoError(msg);
  }
  return m;
}

std::vector<ObjectSample> ReadObjectManifest(const std::filesystem::path& manifest) {
  const auto where = [&](int line) {
    return "object manifest " + manifest.string() + (line > 0 ? ":" + std::to_string(line) : std::string());
  };
  std::vector<ObjectSample> out;
  std::map<std::string, size_t> column;
  size_t header_cells = 0;
  bool header = true;
  const std::filesystem::path base = manifest.parent_path();
  for (const internal::CsvRow& row : internal::ReadCsvRows(manifest)) {
    const std::vector<std::string>& cells = row.cells;
    if (header) {
      for (size_t i = 0; i < cells.size(); ++i) column[cells[i]] = i;
      for (const char* name : {"depth", "mask", "label"}) {
        if (!column.count(name))
          throw IoError(where(row.line) + ": the header lacks the column '" + name +
                        "' (expected depth,mask,label[,color][,depth_unit_m]; got '" + row.text + "')");
      }
      header_cells = cells.size();
      header = false;
      continue;
    }
    if (cells.size() != header_cells)
      throw IoError(where(row.line) + ": expected " + std::to_string(header_cells) + " cells (got " +
                    std::to_string(cells.size()) + " in '" + row.text + "')");
    const auto cell = [&](const char* name) -> std::string {
      const auto it = column.find(name);
      return it == column.end() ? std::string() : cells[it->second];
    };
    ObjectSample s;
    s.line = row.line;
    s.label = cell("label");
    if (s.label.empty()) throw IoError(where(row.line) + ": empty label");
    if (cell("depth").empty() || cell("mask").empty())
      throw IoError(where(row.line) + ": depth and mask paths are required");
    s.depth = base / cell("depth");
    s.mask = base / cell("mask");
    if (!cell("color").empty()) s.color = base / cell("color");
    const std::string unit = cell("depth_unit_m");
    if (!unit.empty()) {
      char* end = nullptr;
      s.depth_unit_m = std::strtod(unit.c_str(), &end);
      if (end == unit.c_str() || *end != '\0' || !(s.depth_unit_m > 0) || s.depth_unit_m > 1)
        throw IoError(where(row.line) + ": depth_unit_m must be a number of metres in (0, 1] (got '" + unit + "')");
    }
    for (const std::filesystem::path* f : {&s.depth, &s.mask}) {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(*f, ec))
        throw IoError(where(row.line) + ": " + f->string() + ": no such file");
    }
    out.push_back(std::move(s));
  }
  if (header) throw IoError(where(0) + ": empty file (no header)");
  if (out.empty()) throw IoError(where(0) + ": no samples listed");
  return out;
}

}  // namespace rgbdhand
