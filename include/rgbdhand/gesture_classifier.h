#pragma once

/// \file gesture_classifier.h
/// Gesture classifiers over described hands (issue 6; docs/gestures.md):
///   femd    nearest templates under FEMD (Ren, Yuan, Meng, Zhang 2013);
///   tree    3D central moments + a CART tree, cost-complexity pruned at the level chosen by k-fold CV
///           (the pointing paper);
///   svm     HOG of the normalised silhouette and depth crop + curve features, RBF SVM (the default).
/// Training and prediction are deterministic.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/ml.hpp>

#include "rgbdhand/hand.h"
#include "rgbdhand/hand_features.h"
#include "rgbdhand/hand_shape.h"

namespace rgbdhand {

enum class GestureClassifierKind { kFemd, kTree, kSvm };
std::string ToString(GestureClassifierKind kind);  ///< "femd", "tree", "svm"
std::optional<GestureClassifierKind> GestureClassifierKindFromString(std::string_view name);
std::vector<std::string> GestureClassifierNames();

/// One hand to classify: its description (mask, bbox, contour, palm, wrist; DescribeHand) and the
/// depth it came from (empty depth = a bare silhouette).
struct GestureInput {
  HandObservation hand;
  HandDepth depth;
};

/// The hand's features, computed once per input.
struct GestureFeatures {
  CenterDistanceCurve curve;
  std::vector<FingerSegment> fingers;
  FemdSignature signature;
  std::vector<double> moments;  ///< CentralMoments3d.
  std::vector<float> appearance;  ///< HOG of the crops + curve summary (the svm's input).
};

struct TreeParams {
  int max_depth = 12;        ///< Of the grown tree, before pruning; 1..30.
  int min_samples_split = 2; ///< >= 2.
  int cv_folds = 5;          ///< Folds choosing the pruning level; 2..20.
  bool one_se_rule = true;   ///< Take the simplest tree within one standard error of the best.
};

struct SvmParams {
  int crop_px = 48;          ///< Side of the normalised crop (multiple of 8); 32..128. HOG: 8 px cells,
                             ///< 2x2-cell blocks, stride 8, 9 unsigned orientation bins, L2-Hys.
  double palm_crop_radii = 0;   ///< > 0: the crop is a square this many palm radii wide around the palm
                                ///< (shifted by palm_crop_shift_radii along the hand axis); 0 = the
                                ///< mask's bounding box.
  double palm_crop_shift_radii = 1.0;
  bool align_axis = false;      ///< Rotate the crop so the hand axis points up (for hands at any in-plane
                                ///< rotation; the real sets are upright and keep it off).
  int thumb_px = 16;         ///< Side of the thumbnail block (the depth crop, or the silhouette); 4..64.
  double c = 10;             ///< RBF SVM C; > 0.
  double gamma = 0;          ///< RBF gamma on the weighted features; 0 = 1 / (sum of the block weights).
  bool depth_channel = true; ///< Use the depth crop (HOG and thumbnail) when depth exists.
  double depth_range_m = 0.06;       ///< Metric: depth crop spans +-this around the hand's median depth.
  double depth_range_units = 30;     ///< Relative depth: the same, in depth units.
  bool depth_relief = true;   ///< Fill the depth crop's background with the median level (see docs).
  /// Blocks: HOG of the silhouette, HOG of the depth crop, the thumbnail, the curve (36 values). Each
  /// block is centred and scaled so its total variance over the training set equals its weight, so
  /// every cue counts by its weight whatever its length.
  double hog_weight = 1.0;
  double thumb_weight = 1.0;
  double curve_weight = 0.5;
};

struct GestureClassifierParams {
  GestureClassifierKind kind = GestureClassifierKind::kSvm;
  CurveParams curve;
  FingerParams fingers;
  FemdParams femd;
  MomentParams moments;
  TreeParams tree;
  SvmParams svm;
  int femd_templates_per_class = 100;  ///< femd: templates kept per class (k-medoids-free: evenly
                                       ///< spaced training samples); 1..1000.
  uint64_t seed = 1;                   ///< Fold assignment and any sampling.
  std::vector<std::string> Validate() const;
};

/// A CART node (the tree classifier). Leaves have feature = -1.
struct TreeNode {
  int feature = -1;
  double threshold = 0;  ///< Go left when x[feature] <= threshold.
  int left = -1, right = -1;
  int label = 0;                 ///< Majority label index at the node.
  std::vector<double> counts;    ///< Training samples per label at the node.
};

struct GestureTemplate {
  int label = 0;
  FemdSignature signature;
};

/// A trained classifier, whatever its kind; fields not used by the kind stay empty.
struct GestureModel {
  GestureClassifierParams params;
  std::vector<std::string> labels;  ///< The label set, sorted.
  std::vector<GestureTemplate> templates;  ///< femd
  std::vector<TreeNode> tree;              ///< tree (node 0 = root)
  double tree_alpha = 0;                   ///< The chosen cost-complexity level.
  std::string svm_yaml;                    ///< svm: the cv::ml::SVM as YAML text (cv::FileStorage, memory)
  std::vector<float> feature_mean, feature_scale;  ///< svm: standardisation of the features.
};

struct GesturePrediction {
  std::string label;
  int label_index = -1;
  double confidence = 0;  ///< 0..1
};

/// Features of one input under `params` (curve, fingers, signature, moments, appearance).
GestureFeatures ComputeGestureFeatures(const GestureInput& input, const GestureClassifierParams& params);

/// Trains from features and labels (same length, at least two distinct labels).
/// \throws InvalidArgument on invalid params or inputs.
GestureModel TrainGestureClassifier(const std::vector<GestureFeatures>& features,
                                    const std::vector<std::string>& labels, const GestureClassifierParams& params);

/// A model ready to predict (the SVM deserialised once).
class GestureClassifier {
 public:
  explicit GestureClassifier(GestureModel model);
  const GestureModel& model() const { return model_; }
  GesturePrediction Predict(const GestureFeatures& features) const;
  GesturePrediction Predict(const GestureInput& input) const;

 private:
  GestureModel model_;
  cv::Ptr<cv::ml::SVM> svm_;
};

// ---- helpers shared with the CLI and tests ---------------------------------------------------

/// Deterministic stratified fold index per sample (0..folds-1), shuffled by `seed`.
std::vector<int> StratifiedFolds(const std::vector<std::string>& labels, int folds, uint64_t seed);

/// Grows a CART tree (Gini) on rows of `x` with label indices `y`, then returns its cost-complexity
/// pruning sequence: alphas ascending (alpha_0 = 0) and the pruned tree for each.
struct PruningSequence {
  std::vector<double> alphas;
  std::vector<std::vector<TreeNode>> trees;
};
PruningSequence GrowAndPruneTree(const std::vector<std::vector<double>>& x, const std::vector<int>& y, int classes,
                                 const TreeParams& params);
int PredictTree(const std::vector<TreeNode>& tree, const std::vector<double>& x);
struct PrunedTree {
  std::vector<TreeNode> nodes;
  double alpha = 0;        ///< The chosen cost-complexity level.
  int leaves = 0;
  double cv_error = 0;     ///< Cross-validated error at that level.
};
/// Trains a tree with the pruning level chosen by k-fold CV (see TreeParams).
PrunedTree TrainPrunedTree(const std::vector<std::vector<double>>& x, const std::vector<int>& y, int classes,
                           const TreeParams& params, uint64_t seed);

}  // namespace rgbdhand
