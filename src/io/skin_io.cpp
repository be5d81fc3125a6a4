#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>
#include <opencv2/objdetect.hpp>

#include "io/csv.h"
#include "io/file_storage_check.h"
#include "skin/skin_internal.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/skin_io.h"

namespace rgbdhand {

namespace fs = std::filesystem;

namespace {

constexpr const char* kModelKind = "rgbdhand-skin-model";
constexpr int kModelVersion = 1;

}  // namespace

std::vector<SkinManifestEntry> ReadSkinManifest(const fs::path& manifest) {
  std::vector<SkinManifestEntry> out;
  const fs::path base = manifest.parent_path();
  bool header = true;
  for (const internal::CsvRow& row : internal::ReadCsvRows(manifest)) {
    const int line_no = row.line;
    const std::string& line = row.text;
    const std::vector<std::string>& cells = row.cells;
    if (header) {
      if (cells.size() != 3 || cells[0] != "id" || cells[1] != "image" || cells[2] != "mask") {
        throw IoError("skin manifest " + manifest.string() + ": the header must be 'id,image,mask' (got '" + line + "')");
      }
      header = false;
      continue;
    }
    if (cells.size() != 3 || cells[1].empty() || cells[2].empty()) {
      throw IoError("skin manifest " + manifest.string() + ":" + std::to_string(line_no) +
                    ": expected 3 cells id,image,mask (got '" + line + "')");
    }
    out.push_back({cells[0], base / cells[1], base / cells[2]});
  }
  if (header) throw IoError("skin manifest " + manifest.string() + ": empty file (no 'id,image,mask' header)");
  if (out.empty()) throw IoError("skin manifest " + manifest.string() + ": no images listed");
  return out;
}

SkinTrainingImage ReadSkinExample(const SkinManifestEntry& entry) {
  SkinTrainingImage ex;
  ex.bgr = ReadColorImage(entry.image);
  cv::Mat mask = ReadImage(entry.mask, "skin mask");  // size limits checked before decoding
  if (mask.depth() != CV_8U) throw IoError("skin mask " + entry.mask.string() + ": must be 8-bit");
  if (mask.channels() == 3) cv::cvtColor(mask, mask, cv::COLOR_BGR2GRAY);
  else if (mask.channels() == 4) cv::cvtColor(mask, mask, cv::COLOR_BGRA2GRAY);
  if (mask.size() != ex.bgr.size()) {
    throw IoError("skin mask " + entry.mask.string() + " is " + std::to_string(mask.cols) + "x" + std::to_string(mask.rows) +
                  " but its image " + entry.image.string() + " is " + std::to_string(ex.bgr.cols) + "x" +
                  std::to_string(ex.bgr.rows));
  }
  ex.mask = mask;
  return ex;
}

void SaveSkinModel(const fs::path& path, const SkinModel& model) {
  ThrowIfInvalid(model.Validate(), "SaveSkinModel");
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "kind" << kModelKind;
  fs << "version" << kModelVersion;
  fs << "method" << ToString(model.method);
  fs << "bins" << model.bins;
  fs << "theta" << model.theta;
  fs << "work_max_side" << model.work_max_side;
  fs << "skin_prob" << model.skin_prob;
  fs << "nonskin_prob" << model.nonskin_prob;
  if (model.method == SkinMethod::kForest) {
    fs << "forest" << "{";
    model.forest->write(fs);
    fs << "}";
    if (model.context) {
      fs << "context" << "{";
      model.context->write(fs);
      fs << "}";
    }
  }
  const std::string text = fs.releaseAndGetString();
  WriteFileAtomically(path, [&text](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out) throw IoError("cannot write " + tmp.string());
  });
}

namespace {

/// Empty when the trees read by cv::ml::RTrees::read are consistent enough to predict with; else
/// what is wrong. read() checks little, and predict() follows node and split indices blindly
/// (fuzzing, issue 10: a corrupt forest crashed SkinDetector::Detect).
std::string ForestProblem(const cv::ml::RTrees& forest, int features) {
  if (!forest.isTrained()) return "";  // Validate() reports it
  if (forest.getVarCount() != features) {
    return "it takes " + std::to_string(forest.getVarCount()) + " features, the detector computes " +
           std::to_string(features);
  }
  const std::vector<cv::ml::DTrees::Node>& nodes = forest.getNodes();
  const std::vector<cv::ml::DTrees::Split>& splits = forest.getSplits();
  const int n = static_cast<int>(nodes.size()), ns = static_cast<int>(splits.size());
  const std::vector<int>& roots = forest.getRoots();
  if (roots.empty()) return "no trees";
  for (int r : roots) {
    if (r < 0 || r >= n) return "a tree root outside the nodes";
  }
  for (int i = 0; i < n; ++i) {
    const cv::ml::DTrees::Node& nd = nodes[static_cast<size_t>(i)];
    if (nd.split < 0) continue;  // a leaf
    if (nd.split >= ns || nd.left <= i || nd.left >= n || nd.right <= i || nd.right >= n) {
      return "node " + std::to_string(i) + " has bad children or split";
    }
  }
  for (int i = 0; i < ns; ++i) {
    const cv::ml::DTrees::Split& sp = splits[static_cast<size_t>(i)];
    // (subsetOfs is not checked: it only means something for categorical variables, and ours are ordered.)
    if (sp.varIdx < 0 || sp.varIdx >= features || sp.next >= ns) {
      return "split " + std::to_string(i) + " is malformed (variable " + std::to_string(sp.varIdx) + ", next " +
             std::to_string(sp.next) + ")";
    }
  }
  return "";
}

/// The forest stored under `node` (named `name` in messages), checked to take `features` features.
cv::Ptr<cv::ml::RTrees> ReadForest(const cv::FileNode& node, const std::string& name, int features, const fs::path& path) {
  if (node.empty()) throw IoError("skin model " + path.string() + ": forest model without a '" + name + "' node");
  // rgbdhand trains on ordered features only. A categorical variable (var_type 1) makes predict()
  // look up a category map that the file may not have (fuzzing, issue 10: an OpenCV assertion in
  // SkinDetector::Detect).
  // The forest is a regression forest (skin probability): a classifier flag makes predict() look up
  // class labels the file does not have (fuzzing: a SEGV inside OpenCV's RTrees::predict).
  // Only the current format (3, what RTrees::write writes) with its variable types: OpenCV's
  // reader of older formats dereferenced missing fields (fuzzing: a SEGV inside RTrees::read).
  const cv::FileNode format = node["format"];
  if (format.empty() || !format.isInt() || static_cast<int>(format) != 3 || !node["var_type"].isSeq()) {
    throw IoError("skin model " + path.string() + ": the " + name + " must be in OpenCV's format 3 with its var_type list");
  }
  const cv::FileNode classifier = node["is_classifier"];
  if (!classifier.empty() && (!classifier.isInt() || static_cast<int>(classifier) != 0)) {
    throw IoError("skin model " + path.string() + ": the " + name + " must be a regression forest (is_classifier: 0)");
  }
  const cv::FileNode types = node["var_type"];
  if (types.isSeq()) {
    for (const cv::FileNode& t : types) {
      if (!t.isInt() || static_cast<int>(t) != 0) {
        throw IoError("skin model " + path.string() + ": the " + name + " has a categorical or malformed variable type "
                      "(rgbdhand trains ordered features only)");
      }
    }
  }
  cv::Ptr<cv::ml::RTrees> forest = cv::ml::RTrees::create();
  try {
    forest->read(node);
  } catch (const cv::Exception& e) {
    throw IoError("skin model " + path.string() + ": unreadable " + name + " (" + e.err + ")");
  }
  if (const std::string problem = ForestProblem(*forest, features); !problem.empty()) {
    throw IoError("skin model " + path.string() + ": inconsistent " + name + " (" + problem + ")");
  }
  return forest;
}

/// The fields of an opened model file. \throws IoError, or cv::Exception on a malformed field.
SkinModel ReadSkinModel(const cv::FileStorage& fs, const fs::path& path) {
  std::string kind;
  if (!fs["kind"].empty() && fs["kind"].isString()) fs["kind"] >> kind;
  if (kind != kModelKind) {
    throw IoError("skin model " + path.string() + ": not an rgbdhand skin model (kind '" + kind + "', expected '" +
                  kModelKind + "')");
  }
  int version = 0;
  fs["version"] >> version;
  if (version != kModelVersion) throw IoError("skin model " + path.string() + ": unsupported version " + std::to_string(version));
  SkinModel m;
  std::string method;
  fs["method"] >> method;
  try {
    m.method = SkinMethodFromString(method);
  } catch (const InvalidArgument& e) {
    throw IoError("skin model " + path.string() + ": " + e.what());
  }
  fs["bins"] >> m.bins;
  fs["theta"] >> m.theta;
  fs["work_max_side"] >> m.work_max_side;
  fs["skin_prob"] >> m.skin_prob;
  fs["nonskin_prob"] >> m.nonskin_prob;
  if (m.method == SkinMethod::kForest) {
    m.forest = ReadForest(fs["forest"], "forest", internal::kForestFeatureCount, path);
    // The context stage is optional (single-stage models, and files written before it existed).
    if (!fs["context"].empty()) m.context = ReadForest(fs["context"], "context", internal::kContextFeatureCount, path);
  }
  const std::vector<std::string> problems = m.Validate();
  if (!problems.empty()) throw IoError("skin model " + path.string() + ": incomplete or corrupt (" + problems.front() + ")");
  return m;
}

}  // namespace

SkinModel LoadSkinModel(const fs::path& path) {
  const std::string text = ReadTextFile(path);
  if (const std::string problem = internal::FileStorageTextProblem(text); !problem.empty()) {
    throw IoError("skin model " + path.string() + ": not a YAML/JSON model file (" + problem + ")");
  }
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  } catch (const cv::Exception& e) {
    throw IoError("skin model " + path.string() + ": not a YAML/XML model file (" + e.err + ")");
  } catch (const std::exception& e) {
    // OpenCV's parsers also throw std::length_error and the like on malformed text (fuzzing, issue 10).
    throw IoError("skin model " + path.string() + ": not a YAML/XML model file (" + e.what() + ")");
  }
  if (!fs.isOpened()) throw IoError("skin model " + path.string() + ": not a YAML/XML model file");
  try {
    return ReadSkinModel(fs, path);
  } catch (const Error&) {
    throw;
  } catch (const cv::Exception& e) {
    // A field of the wrong shape (a matrix whose data does not match rows x cols, ...).
    throw IoError("skin model " + path.string() + ": malformed (" + e.err + ")");
  }
}


std::vector<std::string> FaceSampleParams::Validate() const {
  std::vector<std::string> out;
  if (cascade.empty()) out.push_back("cascade must name a file");
  if (!(nose_fraction > 0 && nose_fraction <= 1)) out.push_back("nose_fraction must be in (0, 1]");
  if (!(min_face_fraction > 0 && min_face_fraction < 1)) out.push_back("min_face_fraction must be in (0, 1)");
  if (min_neighbors < 1) out.push_back("min_neighbors must be >= 1");
  return out;
}

struct FaceSampler::Impl {
  // detectMultiScale is not const in OpenCV; the sampler owns its own classifier.
  mutable cv::CascadeClassifier cascade;
};

FaceSampler::FaceSampler(const FaceSampleParams& params) : impl_(std::make_unique<Impl>()), params_(params) {
  ThrowIfInvalid(params.Validate(), "FaceSampler");
  if (!fs::exists(params.cascade)) {
    throw IoError("face cascade " + params.cascade + ": no such file (install Debian's opencv-data)");
  }
  bool ok = false;
  try {
    ok = impl_->cascade.load(params.cascade);
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) throw IoError("face cascade " + params.cascade + ": not a cascade classifier file");
}

FaceSampler::~FaceSampler() = default;
FaceSampler::FaceSampler(FaceSampler&&) noexcept = default;
FaceSampler& FaceSampler::operator=(FaceSampler&&) noexcept = default;

std::optional<cv::Rect> FaceSampler::DetectFace(const cv::Mat& bgr) const {
  if (bgr.empty() || bgr.type() != CV_8UC3) throw InvalidArgument("FaceSampler::DetectFace: bgr must be a non-empty CV_8UC3 image");
  cv::Mat grey;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  cv::equalizeHist(grey, grey);
  const int min_side = std::max(12, int(params_.min_face_fraction * std::min(bgr.cols, bgr.rows)));
  std::vector<cv::Rect> faces;
  impl_->cascade.detectMultiScale(grey, faces, 1.1, params_.min_neighbors, 0, cv::Size(min_side, min_side));
  if (faces.empty()) return std::nullopt;
  return *std::max_element(faces.begin(), faces.end(), [](const cv::Rect& a, const cv::Rect& b) { return a.area() < b.area(); });
}

SkinSample FaceSampler::Sample(const cv::Mat& bgr) const {
  SkinSample s;
  const std::optional<cv::Rect> face = DetectFace(bgr);
  if (face) {
    const cv::Rect patch = NosePatch(*face, params_.nose_fraction) & cv::Rect(0, 0, bgr.cols, bgr.rows);
    if (!patch.empty()) s.region = patch;
  }
  return s;
}

}  // namespace rgbdhand
