// Gesture model files: cv::FileStorage YAML/JSON (issue 6).

#include "rgbdhand/gesture_model_io.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>

#include "io/file_storage_check.h"
#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"

namespace rgbdhand {
namespace {

constexpr const char* kFormat = "rgbdhand-gesture-model";
constexpr int kVersion = 1;

void WriteParams(cv::FileStorage& fs, const GestureClassifierParams& p) {
  fs << "params" << "{";
  fs << "kind" << ToString(p.kind);
  fs << "seed" << std::to_string(p.seed);
  fs << "curve_step_deg" << p.curve.step_deg;
  fs << "finger_method" << ToString(p.fingers.method);
  fs << "finger_threshold" << p.fingers.threshold;
  fs << "rope_length" << p.fingers.rope_length;
  fs << "min_tip" << p.fingers.min_tip;
  fs << "min_height" << p.fingers.min_height;
  fs << "min_mean_width" << p.fingers.min_mean_width;
  fs << "rise_eps" << p.fingers.rise_eps;
  fs << "tip_band" << p.fingers.tip_band;
  fs << "wrist_margin_deg" << p.fingers.wrist_margin_deg;
  fs << "max_fingers" << p.fingers.max_fingers;
  fs << "split_wide" << int(p.fingers.split_wide);
  fs << "finger_width" << p.fingers.finger_width;
  fs << "wide_rope_length" << p.fingers.wide_rope_length;
  fs << "wide_rise_eps" << p.fingers.wide_rise_eps;
  fs << "wide_base" << p.fingers.wide_base;
  fs << "block_ratio" << p.fingers.block_ratio;
  fs << "notch_depth" << p.fingers.notch_depth;
  fs << "finger_width_m" << p.fingers.finger_width_m;
  fs << "femd_beta" << p.femd.beta;
  fs << "femd_templates_per_class" << p.femd_templates_per_class;
  fs << "relative_depth_scale" << p.moments.relative_depth_scale;
  fs << "max_points" << p.moments.max_points;
  fs << "tree_max_depth" << p.tree.max_depth;
  fs << "tree_min_samples_split" << p.tree.min_samples_split;
  fs << "tree_cv_folds" << p.tree.cv_folds;
  fs << "tree_one_se_rule" << int(p.tree.one_se_rule);
  fs << "svm_crop_px" << p.svm.crop_px;
  fs << "svm_c" << p.svm.c;
  fs << "svm_gamma" << p.svm.gamma;
  fs << "svm_depth_channel" << int(p.svm.depth_channel);
  fs << "svm_depth_range_m" << p.svm.depth_range_m;
  fs << "svm_depth_range_units" << p.svm.depth_range_units;
  fs << "svm_curve_weight" << p.svm.curve_weight;
  fs << "svm_hog_weight" << p.svm.hog_weight;
  fs << "svm_thumb_weight" << p.svm.thumb_weight;
  fs << "svm_thumb_px" << p.svm.thumb_px;
  fs << "svm_depth_relief" << int(p.svm.depth_relief);
  fs << "svm_align_axis" << int(p.svm.align_axis);
  fs << "svm_palm_crop_radii" << p.svm.palm_crop_radii;
  fs << "svm_palm_crop_shift_radii" << p.svm.palm_crop_shift_radii;
  fs << "}";
}

/// v as an index when it is a whole number in [lo, hi]; the model files store indices as doubles
/// (casting a NaN or 1e300 to int would be undefined behaviour).
bool ToIndex(double v, int lo, int hi, int& out) {
  if (!std::isfinite(v) || v != std::floor(v) || v < lo || v > hi) return false;
  out = static_cast<int>(v);
  return true;
}

template <typename T>
void Get(const cv::FileNode& n, const char* key, T& v) {
  const cv::FileNode x = n[key];
  if (!x.empty()) x >> v;
}

GestureClassifierParams ReadParams(const cv::FileNode& n, const std::string& where) {
  GestureClassifierParams p;
  std::string kind, method, seed;
  Get(n, "kind", kind);
  const auto k = GestureClassifierKindFromString(kind);
  if (!k) throw IoError(where + ": unknown classifier kind '" + kind + "'");
  p.kind = *k;
  Get(n, "seed", seed);
  if (!seed.empty()) {
    const auto [end, ec] = std::from_chars(seed.data(), seed.data() + seed.size(), p.seed);
    if (ec != std::errc() || end != seed.data() + seed.size()) {
      throw IoError(where + ": seed must be a whole number 0.." + std::to_string(std::numeric_limits<uint64_t>::max()) +
                    " (got '" + seed + "')");
    }
  }
  Get(n, "curve_step_deg", p.curve.step_deg);
  Get(n, "finger_method", method);
  if (!method.empty()) {
    const auto m = FingerMethodFromString(method);
    if (!m) throw IoError(where + ": unknown finger method '" + method + "'");
    p.fingers.method = *m;
  }
  Get(n, "finger_threshold", p.fingers.threshold);
  Get(n, "rope_length", p.fingers.rope_length);
  Get(n, "min_tip", p.fingers.min_tip);
  Get(n, "min_height", p.fingers.min_height);
  Get(n, "min_mean_width", p.fingers.min_mean_width);
  Get(n, "rise_eps", p.fingers.rise_eps);
  Get(n, "tip_band", p.fingers.tip_band);
  Get(n, "wrist_margin_deg", p.fingers.wrist_margin_deg);
  Get(n, "max_fingers", p.fingers.max_fingers);
  int split = 0;  // files before the wide split have no key: off, as they were trained
  Get(n, "split_wide", split);
  p.fingers.split_wide = split != 0;
  Get(n, "finger_width", p.fingers.finger_width);
  Get(n, "wide_rope_length", p.fingers.wide_rope_length);
  Get(n, "wide_rise_eps", p.fingers.wide_rise_eps);
  Get(n, "wide_base", p.fingers.wide_base);
  p.fingers.block_ratio = 0;  // files before the touching-finger pass have no key: off, as trained
  Get(n, "block_ratio", p.fingers.block_ratio);
  Get(n, "notch_depth", p.fingers.notch_depth);
  Get(n, "finger_width_m", p.fingers.finger_width_m);
  Get(n, "femd_beta", p.femd.beta);
  Get(n, "femd_templates_per_class", p.femd_templates_per_class);
  Get(n, "relative_depth_scale", p.moments.relative_depth_scale);
  Get(n, "max_points", p.moments.max_points);
  Get(n, "tree_max_depth", p.tree.max_depth);
  Get(n, "tree_min_samples_split", p.tree.min_samples_split);
  Get(n, "tree_cv_folds", p.tree.cv_folds);
  int b = 1;
  Get(n, "tree_one_se_rule", b);
  p.tree.one_se_rule = b != 0;
  Get(n, "svm_crop_px", p.svm.crop_px);
  Get(n, "svm_c", p.svm.c);
  Get(n, "svm_gamma", p.svm.gamma);
  b = 1;
  Get(n, "svm_depth_channel", b);
  p.svm.depth_channel = b != 0;
  Get(n, "svm_depth_range_m", p.svm.depth_range_m);
  Get(n, "svm_depth_range_units", p.svm.depth_range_units);
  Get(n, "svm_curve_weight", p.svm.curve_weight);
  Get(n, "svm_hog_weight", p.svm.hog_weight);
  Get(n, "svm_thumb_weight", p.svm.thumb_weight);
  Get(n, "svm_thumb_px", p.svm.thumb_px);
  b = p.svm.depth_relief;
  Get(n, "svm_depth_relief", b);
  p.svm.depth_relief = b != 0;
  b = p.svm.align_axis;
  Get(n, "svm_align_axis", b);
  p.svm.align_axis = b != 0;
  Get(n, "svm_palm_crop_radii", p.svm.palm_crop_radii);
  Get(n, "svm_palm_crop_shift_radii", p.svm.palm_crop_shift_radii);
  const std::vector<std::string> problems = p.Validate();
  if (!problems.empty()) throw IoError(where + ": invalid params: " + problems.front());
  return p;
}

}  // namespace

void SaveGestureModel(const std::filesystem::path& path, const GestureModel& m) {
  const bool json = path.extension() == ".json";
  cv::FileStorage fs(json ? ".json" : ".yml",
                     cv::FileStorage::WRITE | cv::FileStorage::MEMORY);  // no base64: see file_storage_check.h
  fs << "format" << kFormat;
  fs << "version" << kVersion;
  fs << "classifier" << ToString(m.params.kind);
  fs << "labels" << m.labels;
  WriteParams(fs, m.params);
  switch (m.params.kind) {
    case GestureClassifierKind::kFemd: {
      // One row per cluster: template index, label index, begin_deg, end_deg, weight.
      std::vector<double> rows;
      int count = 0;
      for (size_t t = 0; t < m.templates.size(); ++t) {
        for (const FemdCluster& c : m.templates[t].signature) {
          rows.insert(rows.end(), {double(t), double(m.templates[t].label), c.begin_deg, c.end_deg, c.weight});
          ++count;
        }
      }
      std::vector<int> template_labels;
      for (const GestureTemplate& t : m.templates) template_labels.push_back(t.label);
      fs << "template_labels" << template_labels;
      fs << "clusters" << cv::Mat(count, 5, CV_64F, rows.data());
      break;
    }
    case GestureClassifierKind::kTree: {
      const int classes = static_cast<int>(m.labels.size());
      cv::Mat nodes(static_cast<int>(m.tree.size()), 5 + classes, CV_64F);
      for (size_t i = 0; i < m.tree.size(); ++i) {
        const TreeNode& n = m.tree[i];
        double* r = nodes.ptr<double>(static_cast<int>(i));
        r[0] = n.feature, r[1] = n.threshold, r[2] = n.left, r[3] = n.right, r[4] = n.label;
        for (int c = 0; c < classes; ++c) r[5 + c] = c < static_cast<int>(n.counts.size()) ? n.counts[c] : 0;
      }
      fs << "tree_alpha" << m.tree_alpha;
      fs << "tree_nodes" << nodes;  // feature (-1 = leaf), threshold, left, right, label, counts...
      break;
    }
    case GestureClassifierKind::kSvm: {
      fs << "feature_mean" << cv::Mat(m.feature_mean, true).reshape(1, 1);
      fs << "feature_scale" << cv::Mat(m.feature_scale, true).reshape(1, 1);
      cv::FileStorage in(m.svm_yaml, cv::FileStorage::READ | cv::FileStorage::MEMORY);
      cv::Ptr<cv::ml::SVM> svm = cv::ml::SVM::create();
      svm->read(in["opencv_ml_svm"]);
      fs << "opencv_ml_svm" << "{";
      svm->write(fs);
      fs << "}";
      break;
    }
  }
  const std::string text = fs.releaseAndGetString();
  WriteFileAtomically(path, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out) throw IoError("cannot write gesture model " + path.string());
  });
}

GestureModel LoadGestureModel(const std::filesystem::path& path) {
  const std::string where = "gesture model " + path.string();
  const std::string text = ReadTextFile(path);
  if (const std::string problem = internal::FileStorageTextProblem(text); !problem.empty()) {
    throw IoError(where + ": not a YAML/JSON model file (" + problem + ")");
  }
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  } catch (const cv::Exception& e) {
    throw IoError(where + ": not a YAML/JSON model file (" + e.what() + ")");
  } catch (const std::exception& e) {
    // OpenCV's parsers also throw std::length_error and the like on malformed text (fuzzing, issue 10).
    throw IoError(where + ": not a YAML/JSON model file (" + e.what() + ")");
  }
  if (!fs.isOpened()) throw IoError(where + ": not a YAML/JSON model file");
  if (!fs.root().isMap()) throw IoError(where + ": not a gesture model (the file is not a map of fields)");
  std::string format;
  int version = 0;
  Get(fs.root(), "format", format);
  Get(fs.root(), "version", version);
  if (format != kFormat) throw IoError(where + ": not a gesture model (format '" + format + "')");
  if (version != kVersion) throw IoError(where + ": unsupported version " + std::to_string(version));
  GestureModel m;
  try {
    m.params = ReadParams(fs["params"], where);
    fs["labels"] >> m.labels;
    if (m.labels.size() < 2) throw IoError(where + ": fewer than two labels");
    switch (m.params.kind) {
      case GestureClassifierKind::kFemd: {
        std::vector<int> template_labels;
        fs["template_labels"] >> template_labels;
        cv::Mat clusters;
        fs["clusters"] >> clusters;
        m.templates.resize(template_labels.size());
        const int classes = static_cast<int>(m.labels.size());
        for (size_t t = 0; t < template_labels.size(); ++t) {
          if (template_labels[t] < 0 || template_labels[t] >= classes) {
            throw IoError(where + ": template " + std::to_string(t) + " has label index " +
                          std::to_string(template_labels[t]) + ", outside the " + std::to_string(classes) + " labels");
          }
          m.templates[t].label = template_labels[t];
        }
        if (!clusters.empty() && (clusters.type() != CV_64FC1 || clusters.cols != 5)) {
          throw IoError(where + ": clusters must be a matrix of doubles with 5 columns (template, label, begin_deg, "
                        "end_deg, weight)");
        }
        for (int i = 0; i < clusters.rows; ++i) {
          const double* r = clusters.ptr<double>(i);
          int t = -1;
          if (!ToIndex(r[0], 0, static_cast<int>(m.templates.size()) - 1, t)) throw IoError(where + ": bad template index");
          if (!std::isfinite(r[2]) || !std::isfinite(r[3]) || !std::isfinite(r[4])) {
            throw IoError(where + ": cluster " + std::to_string(i) + " has a non-finite angle or weight");
          }
          m.templates[t].signature.push_back({r[2], r[3], r[4]});
        }
        break;
      }
      case GestureClassifierKind::kTree: {
        cv::Mat nodes;
        fs["tree_nodes"] >> nodes;
        Get(fs.root(), "tree_alpha", m.tree_alpha);
        const int classes = static_cast<int>(m.labels.size());
        if (nodes.empty() || nodes.type() != CV_64FC1 || nodes.cols != 5 + classes) {
          throw IoError(where + ": tree_nodes has the wrong shape (a matrix of doubles with 5 + labels columns)");
        }
        for (int i = 0; i < nodes.rows; ++i) {
          const double* r = nodes.ptr<double>(i);
          const std::string node = where + ": tree node " + std::to_string(i);
          TreeNode n;
          // feature: -1 = leaf, else an index into the moment features the tree splits on.
          if (!ToIndex(r[0], -1, kMomentFeatureCount - 1, n.feature)) {
            throw IoError(node + " splits on feature " + std::to_string(r[0]) + " (expected -1 or 0.." +
                          std::to_string(kMomentFeatureCount - 1) + ")");
          }
          n.threshold = r[1];
          if (!ToIndex(r[4], 0, classes - 1, n.label)) throw IoError(node + " has a label index outside the labels");
          n.counts.assign(r + 5, r + 5 + classes);
          if (n.feature >= 0 && (!ToIndex(r[2], i + 1, nodes.rows - 1, n.left) || !ToIndex(r[3], i + 1, nodes.rows - 1, n.right))) {
            throw IoError(node + " has bad children");
          }
          m.tree.push_back(n);
        }
        break;
      }
      case GestureClassifierKind::kSvm: {
        cv::Mat mean, scale;
        fs["feature_mean"] >> mean;
        fs["feature_scale"] >> scale;
        if (mean.empty() || mean.total() != scale.total() || mean.type() != CV_32FC1 || scale.type() != CV_32FC1) {
          throw IoError(where + ": bad feature standardisation (feature_mean and feature_scale must be float rows of "
                        "one length)");
        }
        m.feature_mean.assign(mean.ptr<float>(), mean.ptr<float>() + mean.total());
        m.feature_scale.assign(scale.ptr<float>(), scale.ptr<float>() + scale.total());
        cv::Ptr<cv::ml::SVM> svm = cv::ml::SVM::create();
        svm->read(fs["opencv_ml_svm"]);
        if (!svm->isTrained()) throw IoError(where + ": the SVM is missing or unreadable");
        if (svm->getVarCount() != static_cast<int>(mean.total())) {
          throw IoError(where + ": the SVM takes " + std::to_string(svm->getVarCount()) + " features but the "
                        "standardisation has " + std::to_string(mean.total()));
        }
        int svm_classes = 0;
        Get(fs["opencv_ml_svm"], "class_count", svm_classes);
        if (svm->getType() != cv::ml::SVM::C_SVC || svm_classes != static_cast<int>(m.labels.size())) {
          throw IoError(where + ": the SVM must be a C_SVC over the model's " + std::to_string(m.labels.size()) +
                        " labels (it has " + std::to_string(svm_classes) + " classes)");
        }
        // cv::ml::SVM::read checks little: the support vectors and the decision functions' indices
        // into them must agree, or predict() reads out of bounds (fuzzing, issue 10).
        const cv::Mat sv = svm->getSupportVectors();
        if (sv.empty() || sv.type() != CV_32FC1 || sv.cols != svm->getVarCount()) {
          throw IoError(where + ": the SVM's support vectors do not match its feature count");
        }
        const int pairs = svm_classes * (svm_classes - 1) / 2;
        for (int d = 0; d < pairs; ++d) {
          cv::Mat alpha, svidx;
          svm->getDecisionFunction(d, alpha, svidx);
          bool ok = alpha.type() == CV_64FC1 && svidx.type() == CV_32SC1 && alpha.total() == svidx.total() &&
                    svidx.total() > 0;
          for (size_t k = 0; ok && k < svidx.total(); ++k) ok = svidx.at<int>(int(k)) >= 0 && svidx.at<int>(int(k)) < sv.rows;
          if (!ok) throw IoError(where + ": the SVM's decision function " + std::to_string(d) + " is inconsistent");
        }
        cv::FileStorage out(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
        out << "opencv_ml_svm" << "{";
        svm->write(out);
        out << "}";
        m.svm_yaml = out.releaseAndGetString();
        break;
      }
    }
  } catch (const cv::Exception& e) {
    throw IoError(where + ": " + e.what());
  }
  return m;
}

}  // namespace rgbdhand
