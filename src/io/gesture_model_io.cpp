// Gesture model files: cv::FileStorage YAML/JSON (issue 6).

#include "rgbdhand/gesture_model_io.h"

#include <fstream>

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
  if (!seed.empty()) p.seed = std::stoull(seed);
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
                     cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::BASE64);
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
  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  } catch (const cv::Exception& e) {
    throw IoError(where + ": not a YAML/JSON model file (" + e.what() + ")");
  }
  if (!fs.isOpened()) throw IoError(where + ": not a YAML/JSON model file");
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
        for (size_t t = 0; t < template_labels.size(); ++t) m.templates[t].label = template_labels[t];
        for (int i = 0; i < clusters.rows; ++i) {
          const double* r = clusters.ptr<double>(i);
          const int t = static_cast<int>(r[0]);
          if (t < 0 || t >= static_cast<int>(m.templates.size())) throw IoError(where + ": bad template index");
          m.templates[t].signature.push_back({r[2], r[3], r[4]});
        }
        break;
      }
      case GestureClassifierKind::kTree: {
        cv::Mat nodes;
        fs["tree_nodes"] >> nodes;
        Get(fs.root(), "tree_alpha", m.tree_alpha);
        const int classes = static_cast<int>(m.labels.size());
        if (nodes.empty() || nodes.cols != 5 + classes) throw IoError(where + ": tree_nodes has the wrong shape");
        for (int i = 0; i < nodes.rows; ++i) {
          const double* r = nodes.ptr<double>(i);
          TreeNode n;
          n.feature = static_cast<int>(r[0]);
          n.threshold = r[1];
          n.left = static_cast<int>(r[2]);
          n.right = static_cast<int>(r[3]);
          n.label = static_cast<int>(r[4]);
          n.counts.assign(r + 5, r + 5 + classes);
          if (n.feature >= 0 && (n.left <= i || n.right <= i || n.left >= nodes.rows || n.right >= nodes.rows)) {
            throw IoError(where + ": tree node " + std::to_string(i) + " has bad children");
          }
          m.tree.push_back(n);
        }
        break;
      }
      case GestureClassifierKind::kSvm: {
        cv::Mat mean, scale;
        fs["feature_mean"] >> mean;
        fs["feature_scale"] >> scale;
        if (mean.empty() || mean.total() != scale.total()) throw IoError(where + ": bad feature standardisation");
        m.feature_mean.assign(mean.ptr<float>(), mean.ptr<float>() + mean.total());
        m.feature_scale.assign(scale.ptr<float>(), scale.ptr<float>() + scale.total());
        cv::Ptr<cv::ml::SVM> svm = cv::ml::SVM::create();
        svm->read(fs["opencv_ml_svm"]);
        if (!svm->isTrained()) throw IoError(where + ": the SVM is missing or unreadable");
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
