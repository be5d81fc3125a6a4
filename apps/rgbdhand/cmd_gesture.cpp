// rgbdhand curve / train gestures / eval gestures / eval fingertips (issue 6; docs/gestures.md).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli.h"
#include "progress.h"
#include "rgbdhand/camera.h"
#include "rgbdhand/gesture_classifier.h"
#include "rgbdhand/gesture_manifest.h"
#include "rgbdhand/gesture_model_io.h"
#include "rgbdhand/hand_features.h"
#include "rgbdhand/hand_shape.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/segmentation.h"
#include "rgbdhand/synth.h"

namespace rgbdhand::cli {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// ---- options shared by the commands -----------------------------------------------------------

struct FeatureOptions {
  std::string finger_method = "lasso";
  bool split_wide = FingerParams{}.split_wide;
  double threshold = FingerParams{}.threshold;
  double rope = FingerParams{}.rope_length;
  double step_deg = CurveParams{}.step_deg;
  double band_m = 0.15;      // nearest-blob segmentation band, metric depth
  double band_units = 22;    // the same, relative depth units
  bool segmenter = true;     // depth input: the segmentation module first
  std::string seg_method = "sphere-grow";  // its method
  int crop_threshold = 48;   // hand_crop input: hand where the crop's grey value > this
  SvmParams svm;
  std::vector<double> svm_weights;
  bool cut_wrist = true;     // DescribeHand's wrist cut
};

void AddFeatureOptions(CLI::App& cmd, FeatureOptions& o) {
  cmd.add_option("--finger-method", o.finger_method, "Finger segments: lasso or threshold")->capture_default_str();
  cmd.add_option("--threshold", o.threshold, "Threshold decomposition height, palm radii")->capture_default_str();
  cmd.add_flag("--split-wide", o.split_wide, "Lasso: split wide pillars (touching fingers) by the finger width")
      ->capture_default_str();
  cmd.add_option("--rope", o.rope, "Lasso rope length (about a finger's width), palm radii")->capture_default_str();
  cmd.add_option("--step", o.step_deg, "Curve angular step, degrees")->capture_default_str();
  cmd.add_option("--band-m", o.band_m,
                 "Depth input, metric: the hand is the largest blob within this depth of the nearest point, m")
      ->capture_default_str();
  cmd.add_option("--band-units", o.band_units, "Depth input, relative depth: the same band in depth units")
      ->capture_default_str();
  cmd.add_flag("!--no-segmenter", o.segmenter,
               "Depth input: skip the segmentation module (HandSegmenter) and take the nearest blob directly");
  cmd.add_option("--svm-crop", o.svm.crop_px, "svm: normalised crop side, px (multiple of 8)")->capture_default_str();
  cmd.add_option("--svm-palm-crop", o.svm.palm_crop_radii, "svm: palm-centred crop, palm radii wide; 0 = bounding box")
      ->capture_default_str();
  cmd.add_flag("--svm-relief", o.svm.depth_relief, "svm: depth crop background at the median level")
      ->capture_default_str();
  cmd.add_flag("--svm-align,!--no-svm-align", o.svm.align_axis, "svm: rotate the crop so the hand axis points up")->capture_default_str();
  cmd.add_option("--svm-thumb", o.svm.thumb_px, "svm: thumbnail side, px")->capture_default_str();
  cmd.add_option("--svm-c", o.svm.c, "svm: C")->capture_default_str();
  cmd.add_option("--svm-depth-range", o.svm.depth_range_m, "svm: metric depth crop half range, m")->capture_default_str();
  cmd.add_option("--svm-depth-range-units", o.svm.depth_range_units, "svm: relative depth crop half range, units")
      ->capture_default_str();
  cmd.add_option("--svm-weights", o.svm_weights, "svm: block weights hog,thumbnail,curve");
  cmd.add_flag("!--no-wrist-cut", o.cut_wrist, "Keep the forearm (no wrist cut) in crops");
  cmd.add_option("--seg-method", o.seg_method, "Depth input: the segmentation method (segment --help)")
      ->capture_default_str();
  cmd.add_option("--crop-threshold", o.crop_threshold, "hand_crop input: hand where the crop's grey value > this")
      ->capture_default_str();
}

void ApplyFeatureOptions(const FeatureOptions& o, GestureClassifierParams& p) {
  const auto m = FingerMethodFromString(o.finger_method);
  if (!m) throw UsageError("--finger-method must be lasso or threshold (got '" + o.finger_method + "')");
  p.fingers.method = *m;
  p.fingers.threshold = o.threshold;
  p.fingers.rope_length = o.rope;
  p.fingers.split_wide = o.split_wide;
  p.curve.step_deg = o.step_deg;
  p.svm = o.svm;
  if (!o.svm_weights.empty()) {
    if (o.svm_weights.size() != 3) throw UsageError("--svm-weights takes three numbers: hog thumbnail curve");
    p.svm.hog_weight = o.svm_weights[0];
    p.svm.thumb_weight = o.svm_weights[1];
    p.svm.curve_weight = o.svm_weights[2];
  }
}

enum class InputMode { kDepth, kHandCrop };

InputMode ParseInputMode(const std::string& s) {
  if (s == "depth") return InputMode::kDepth;
  if (s == "hand_crop") return InputMode::kHandCrop;
  throw UsageError("--input must be depth or hand_crop (got '" + s + "')");
}

// ---- from an image to a described hand --------------------------------------------------------

// The nearest blob of a depth frame: valid pixels within `band` depth units of the nearest reading
// (its 0.5th percentile, robust to speckle), after a 5x5 median; the largest 8-connected component.
// A stand-in for the segmentation module's full pipeline that suits the gesture sets (one hand in
// front of everything else).
std::optional<cv::Rect> NearestBlob(const cv::Mat& depth16, double band_units, cv::Mat& mask_out) {
  cv::Mat d;
  cv::medianBlur(depth16, d, 5);
  std::vector<uint16_t> vals;
  for (int r = 0; r < d.rows; ++r) {
    const uint16_t* p = d.ptr<uint16_t>(r);
    for (int c = 0; c < d.cols; ++c) {
      if (p[c]) vals.push_back(p[c]);
    }
  }
  if (vals.size() < 20) return std::nullopt;
  const size_t k = vals.size() / 200;
  std::nth_element(vals.begin(), vals.begin() + k, vals.end());
  const double near = vals[k];
  cv::Mat band = (d > 0) & (d <= near + band_units);
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(band, labels, stats, centroids, 8, CV_32S);
  int best = 0, best_area = 0;
  for (int i = 1; i < n; ++i) {
    if (stats.at<int>(i, cv::CC_STAT_AREA) > best_area) best_area = stats.at<int>(i, cv::CC_STAT_AREA), best = i;
  }
  if (best == 0) return std::nullopt;
  const cv::Rect box(stats.at<int>(best, cv::CC_STAT_LEFT), stats.at<int>(best, cv::CC_STAT_TOP),
                     stats.at<int>(best, cv::CC_STAT_WIDTH), stats.at<int>(best, cv::CC_STAT_HEIGHT));
  mask_out = (labels(box) == best);
  return box;
}

// A depth image as stored: 16-bit, or 8-bit relative depth (the Senz3D frames).
cv::Mat ReadAnyDepth(const std::string& path) {
  GestureSample s;
  s.id = path;
  s.depth = path;
  s.depth_unit_m = 0;
  const RgbdFrame f = ReadGestureFrame(s);  // widens 8-bit depth (value + 1, 255 = invalid)
  return f.depth;
}

// An empty hand (nothing found): features of an empty mask.
GestureInput EmptyInput(cv::Size size) {
  GestureInput in;
  in.hand.bbox_px = cv::Rect(0, 0, size.width, size.height);
  in.hand.mask = cv::Mat::zeros(size, CV_8UC1);
  return in;
}

// Where a cropped forearm leaves the crop: the centroid of the mask's pixels on the image side (2 px
// band) that the mask touches most; when it touches no side, the middle of the bottom row (the
// gesture sets' crops are upright, the forearm comes from below).
std::optional<cv::Point2d> ArmHint(const cv::Mat& mask) {
  constexpr int kBand = 2;
  const cv::Rect sides[4] = {{0, 0, mask.cols, kBand},
                             {0, mask.rows - kBand, mask.cols, kBand},
                             {0, 0, kBand, mask.rows},
                             {mask.cols - kBand, 0, kBand, mask.rows}};
  const cv::Rect whole(0, 0, mask.cols, mask.rows);
  int best = -1, best_count = 3;
  for (int i = 0; i < 4; ++i) {
    const cv::Rect side = sides[i] & whole;  // a crop narrower than the band: what of it there is
    if (side.empty()) continue;
    const int n = cv::countNonZero(mask(side));
    if (n > best_count) best_count = n, best = i;
  }
  // No side touched: crops of upright hands (the gesture sets) have the forearm below.
  if (best < 0) return cv::Point2d(0.5 * (mask.cols - 1), mask.rows - 1);
  const cv::Rect side = sides[best] & whole;
  const cv::Moments m = cv::moments(mask(side), true);
  return cv::Point2d(side.x + m.m10 / m.m00, side.y + m.m01 / m.m00);
}

GestureInput DescribeSilhouette(const cv::Mat& mask) {
  const std::optional<HandObservation> h =
      DescribeHand(mask, cv::Rect(0, 0, mask.cols, mask.rows), HandDepth{}, HandShapeParams{}, ArmHint(mask));
  if (!h) return EmptyInput(mask.size());
  GestureInput in;
  in.hand = *h;
  return in;
}

// The hand of a depth frame. A hand crop (a frame smaller than 320x240, as the ASL set's) is the
// hand already: its nearest blob, the forearm side where the blob leaves the crop. A full frame goes
// through the segmentation module (issue 5; its first hand), falling back to the nearest blob.
GestureInput DescribeDepth(const RgbdFrame& frame, const FeatureOptions& fo) {
  HandDepth hd{frame.depth, frame.depth_unit_m, frame.calibration.depth};
  GestureInput in;
  in.depth = hd;
  const bool crop = frame.depth.cols < 320 && frame.depth.rows < 240;
  if (fo.segmenter && !crop) {
    SegmentationParams sp;
    const auto method = SegmentMethodFromString(fo.seg_method);
    if (!method) throw UsageError("--seg-method: unknown method '" + fo.seg_method + "'");
    sp.method = *method;
    const HandSegmenter segmenter(sp);
    const SegmentationResult r = segmenter.Segment(frame);
    if (!r.hands.empty()) {
      in.hand = r.hands.front();
      return in;
    }
  }
  const double band = frame.depth_unit_m > 0 ? fo.band_m / frame.depth_unit_m : fo.band_units;
  cv::Mat mask;
  const std::optional<cv::Rect> box = NearestBlob(frame.depth, band, mask);
  if (!box) return EmptyInput(frame.depth.size());
  std::optional<cv::Point2d> hint;
  if (crop) {
    cv::Mat full = cv::Mat::zeros(frame.depth.size(), CV_8UC1);
    mask.copyTo(full(*box));
    hint = ArmHint(full);
  }
  const std::optional<HandObservation> h = DescribeHand(mask, *box, hd, HandShapeParams{.cut_wrist = fo.cut_wrist}, hint);
  if (!h) return EmptyInput(frame.depth.size());
  in.hand = *h;
  return in;
}

GestureInput LoadSampleInput(const GestureSample& s, InputMode mode, const FeatureOptions& fo) {
  if (mode == InputMode::kHandCrop) return DescribeSilhouette(ReadGestureCrop(s, fo.crop_threshold));
  return DescribeDepth(ReadGestureFrame(s), fo);
}

// ---- metrics ----------------------------------------------------------------------------------

struct Evaluation {
  std::string classifier;
  std::vector<std::string> labels;
  std::vector<std::vector<int>> confusion;  // [truth][predicted]
  std::vector<std::string> ids, truth, predicted;
  std::vector<double> confidence;
  double ms_per_sample = 0;
  double accuracy = 0, macro_f1 = 0;
  std::vector<double> precision, recall, f1;
  std::vector<int> support;
};

void Finish(Evaluation& e) {
  const int k = static_cast<int>(e.labels.size());
  e.confusion.assign(k, std::vector<int>(k, 0));
  auto index = [&](const std::string& l) {
    return static_cast<int>(std::find(e.labels.begin(), e.labels.end(), l) - e.labels.begin());
  };
  int correct = 0;
  for (size_t i = 0; i < e.truth.size(); ++i) {
    const int t = index(e.truth[i]), p = index(e.predicted[i]);
    if (t < k && p < k) ++e.confusion[t][p];
    correct += e.truth[i] == e.predicted[i];
  }
  e.accuracy = e.truth.empty() ? 0 : double(correct) / double(e.truth.size());
  e.precision.assign(k, 0);
  e.recall.assign(k, 0);
  e.f1.assign(k, 0);
  e.support.assign(k, 0);
  double sum_f1 = 0;
  for (int c = 0; c < k; ++c) {
    int tp = e.confusion[c][c], col = 0, row = 0;
    for (int j = 0; j < k; ++j) col += e.confusion[j][c], row += e.confusion[c][j];
    e.support[c] = row;
    e.precision[c] = col ? double(tp) / col : 0;
    e.recall[c] = row ? double(tp) / row : 0;
    e.f1[c] = e.precision[c] + e.recall[c] > 0 ? 2 * e.precision[c] * e.recall[c] / (e.precision[c] + e.recall[c]) : 0;
    sum_f1 += e.f1[c];
  }
  e.macro_f1 = k ? sum_f1 / k : 0;
}

void PrintEvaluation(const Evaluation& e, const std::string& what) {
  std::printf("%s: classifier %s, %zu samples, %.3f ms per sample\n", what.c_str(), e.classifier.c_str(), e.truth.size(),
              e.ms_per_sample);
  std::printf("accuracy %.4f  macro-F1 %.4f\n", e.accuracy, e.macro_f1);
  std::printf("%-10s %9s %9s %9s %8s\n", "label", "precision", "recall", "F1", "support");
  for (size_t c = 0; c < e.labels.size(); ++c) {
    std::printf("%-10s %9.3f %9.3f %9.3f %8d\n", e.labels[c].c_str(), e.precision[c], e.recall[c], e.f1[c], e.support[c]);
  }
  std::printf("confusion (rows = truth, columns = predicted):\n%-10s", "");
  for (const std::string& l : e.labels) std::printf(" %5s", l.substr(0, 5).c_str());
  std::printf("\n");
  for (size_t r = 0; r < e.labels.size(); ++r) {
    std::printf("%-10s", e.labels[r].c_str());
    for (size_t c = 0; c < e.labels.size(); ++c) std::printf(" %5d", e.confusion[r][c]);
    std::printf("\n");
  }
}

nlohmann::ordered_json ToJson(const Evaluation& e) {
  nlohmann::ordered_json j;
  j["classifier"] = e.classifier;
  j["samples"] = e.truth.size();
  j["accuracy"] = e.accuracy;
  j["macro_f1"] = e.macro_f1;
  j["ms_per_sample"] = e.ms_per_sample;
  j["labels"] = e.labels;
  j["confusion"] = e.confusion;
  j["per_class"] = nlohmann::json::array();
  for (size_t c = 0; c < e.labels.size(); ++c) {
    j["per_class"].push_back({{"label", e.labels[c]}, {"precision", e.precision[c]}, {"recall", e.recall[c]},
                              {"f1", e.f1[c]}, {"support", e.support[c]}});
  }
  j["predictions"] = nlohmann::json::array();
  for (size_t i = 0; i < e.ids.size(); ++i) {
    j["predictions"].push_back(
        {{"id", e.ids[i]}, {"label", e.truth[i]}, {"predicted", e.predicted[i]}, {"confidence", e.confidence[i]}});
  }
  return j;
}

// ---- loading a manifest's features ------------------------------------------------------------

struct LoadedSet {
  std::vector<GestureSample> samples;
  std::vector<GestureInput> inputs;
};

LoadedSet LoadSet(const std::string& manifest, InputMode mode, const FeatureOptions& fo, const GlobalOptions& g) {
  LoadedSet set;
  set.samples = ReadGestureManifest(manifest);
  Progress p("reading " + manifest, int64_t(set.samples.size()), !g.quiet);
  for (size_t i = 0; i < set.samples.size(); ++i) {
    set.inputs.push_back(LoadSampleInput(set.samples[i], mode, fo));
    p.Update(int64_t(i + 1));
  }
  p.Finish();
  return set;
}

std::vector<GestureClassifierKind> ParseClassifiers(const std::string& text) {
  std::vector<GestureClassifierKind> out;
  if (text == "all") {
    return {GestureClassifierKind::kFemd, GestureClassifierKind::kTree, GestureClassifierKind::kSvm};
  }
  std::stringstream ss(text);
  std::string name;
  while (std::getline(ss, name, ',')) {
    const auto k = GestureClassifierKindFromString(name);
    if (!k) throw UsageError("unknown classifier '" + name + "' (femd, tree, svm or all)");
    out.push_back(*k);
  }
  if (out.empty()) throw UsageError("--classifier names no classifier");
  return out;
}

// ---- train gestures ---------------------------------------------------------------------------

struct TrainOptions {
  std::string manifest, out, classifier = "svm", input = "depth";
  FeatureOptions features;
  uint64_t seed = 1;
};

void RunTrain(const TrainOptions& o, const GlobalOptions& g) {
  GestureClassifierParams params;
  const std::vector<GestureClassifierKind> kinds = ParseClassifiers(o.classifier);
  if (kinds.size() != 1) throw UsageError("train gestures takes one --classifier");
  params.kind = kinds[0];
  params.seed = o.seed;
  ApplyFeatureOptions(o.features, params);
  ThrowIfInvalid(params.Validate(), "train gestures");
  const LoadedSet set = LoadSet(o.manifest, ParseInputMode(o.input), o.features, g);
  std::vector<GestureFeatures> feats;
  std::vector<std::string> labels;
  for (size_t i = 0; i < set.inputs.size(); ++i) {
    feats.push_back(ComputeGestureFeatures(set.inputs[i], params));
    labels.push_back(set.samples[i].label);
  }
  const GestureModel model = TrainGestureClassifier(feats, labels, params);
  SaveGestureModel(o.out, model);
  Note(g, "wrote " + ToString(params.kind) + " gesture model (" + std::to_string(model.labels.size()) + " labels, " +
              std::to_string(feats.size()) + " samples, input " + o.input + ") to " + o.out);
}

// ---- eval gestures ----------------------------------------------------------------------------

struct EvalOptions {
  std::string model, manifest, protocol = "holdout", classifier = "svm", input = "depth", heatmap;
  int folds = 5;
  uint64_t seed = 1;
  bool json = false;
  FeatureOptions features;
};

Evaluation EvaluateHoldout(const EvalOptions& o, const GlobalOptions& g) {
  const GestureClassifier clf(LoadGestureModel(o.model));
  const LoadedSet set = LoadSet(o.manifest, ParseInputMode(o.input), o.features, g);
  Evaluation e;
  e.classifier = ToString(clf.model().params.kind);
  e.labels = clf.model().labels;
  double ms = 0;
  for (size_t i = 0; i < set.inputs.size(); ++i) {
    const auto t0 = Clock::now();
    const GesturePrediction p = clf.Predict(set.inputs[i]);
    ms += MsSince(t0);
    e.ids.push_back(set.samples[i].id);
    e.truth.push_back(set.samples[i].label);
    e.predicted.push_back(p.label);
    e.confidence.push_back(p.confidence);
    if (std::find(e.labels.begin(), e.labels.end(), set.samples[i].label) == e.labels.end()) {
      e.labels.push_back(set.samples[i].label);  // a label the model never saw: counted as an error
    }
  }
  e.ms_per_sample = set.inputs.empty() ? 0 : ms / double(set.inputs.size());
  Finish(e);
  return e;
}

std::vector<Evaluation> EvaluateKfold(const EvalOptions& o, const GlobalOptions& g) {
  if (o.folds < 2) throw UsageError("--folds must be >= 2");
  const LoadedSet set = LoadSet(o.manifest, ParseInputMode(o.input), o.features, g);
  std::vector<std::string> labels;
  for (const GestureSample& s : set.samples) labels.push_back(s.label);
  const std::vector<int> fold = StratifiedFolds(labels, o.folds, o.seed);
  std::vector<Evaluation> out;
  for (GestureClassifierKind kind : ParseClassifiers(o.classifier)) {
    GestureClassifierParams params;
    params.kind = kind;
    params.seed = o.seed;
    ApplyFeatureOptions(o.features, params);
    ThrowIfInvalid(params.Validate(), "eval gestures");
    double feature_ms = 0;
    std::vector<GestureFeatures> feats;
    for (const GestureInput& in : set.inputs) {
      const auto t0 = Clock::now();
      feats.push_back(ComputeGestureFeatures(in, params));
      feature_ms += MsSince(t0);
    }
    Evaluation e;
    e.classifier = ToString(kind);
    e.labels = labels;
    std::sort(e.labels.begin(), e.labels.end());
    e.labels.erase(std::unique(e.labels.begin(), e.labels.end()), e.labels.end());
    e.ids.resize(labels.size());
    e.truth = labels;
    e.predicted.resize(labels.size());
    e.confidence.resize(labels.size());
    double predict_ms = 0;
    Progress p("k-fold " + e.classifier, o.folds, !g.quiet);
    for (int f = 0; f < o.folds; ++f) {
      std::vector<GestureFeatures> tf;
      std::vector<std::string> tl;
      for (size_t i = 0; i < labels.size(); ++i) {
        if (fold[i] != f) tf.push_back(feats[i]), tl.push_back(labels[i]);
      }
      const GestureClassifier clf(TrainGestureClassifier(tf, tl, params));
      for (size_t i = 0; i < labels.size(); ++i) {
        if (fold[i] != f) continue;
        const auto t0 = Clock::now();
        const GesturePrediction pr = clf.Predict(feats[i]);
        predict_ms += MsSince(t0);
        e.ids[i] = set.samples[i].id;
        e.predicted[i] = pr.label;
        e.confidence[i] = pr.confidence;
      }
      p.Update(f + 1);
    }
    p.Finish();
    e.ms_per_sample = (feature_ms + predict_ms) / double(std::max<size_t>(1, labels.size()));
    Finish(e);
    out.push_back(e);
  }
  return out;
}

void RunEval(const EvalOptions& o, const GlobalOptions& g) {
  std::vector<Evaluation> results;
  std::string what;
  if (o.protocol == "kfold") {
    results = EvaluateKfold(o, g);
    what = std::to_string(o.folds) + "-fold CV on " + o.manifest + " (input " + o.input + ")";
  } else if (o.protocol == "holdout") {
    if (o.model.empty()) throw UsageError("eval gestures needs --model (or --protocol kfold)");
    results.push_back(EvaluateHoldout(o, g));
    what = o.model + " on " + o.manifest + " (input " + o.input + ")";
  } else {
    throw UsageError("--protocol must be holdout or kfold (got '" + o.protocol + "')");
  }
  for (const Evaluation& e : results) {
    std::string path = o.heatmap;
    if (path.empty()) {
      path = o.protocol == "kfold" ? "gestures-kfold-" + e.classifier + ".confusion.png" : o.model + ".confusion.png";
    } else if (results.size() > 1) {
      const auto dot = path.rfind('.');
      path = path.substr(0, dot) + "-" + e.classifier + (dot == std::string::npos ? ".png" : path.substr(dot));
    }
    WriteConfusionHeatMap(path, e.labels, e.confusion);
    Note(g, "confusion heat map (" + e.classifier + "): " + path);
  }
  if (o.json) {
    if (results.size() == 1) {
      std::cout << ToJson(results[0]).dump(2) << "\n";
    } else {
      nlohmann::ordered_json j;
      j["results"] = nlohmann::json::array();
      for (const Evaluation& e : results) j["results"].push_back(ToJson(e));
      std::cout << j.dump(2) << "\n";
    }
    return;
  }
  for (const Evaluation& e : results) PrintEvaluation(e, what);
}

// ---- curve --------------------------------------------------------------------------------------

struct CurveOptions {
  std::string image, csv, png, overlay;
  bool crop = false;
  bool relative = false;
  double depth_unit_m = 0.001;
  FeatureOptions features;
};

void PlotCurve(const std::string& path, const CenterDistanceCurve& curve, const std::vector<FingerSegment>& fingers,
               const FingerParams& fp) {
  const int w = 760, h = 320, left = 40, bottom = 30;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const double ymax = 4.5;
  auto to_px = [&](double angle, double d) {
    return cv::Point(left + static_cast<int>(std::lround(angle / 360.0 * (w - left - 10))),
                     h - bottom - static_cast<int>(std::lround(std::min(d, ymax) / ymax * (h - bottom - 10))));
  };
  for (int a = 0; a <= 360; a += 45) {
    cv::line(img, to_px(a, 0), to_px(a, ymax), {225, 225, 225});
    cv::putText(img, std::to_string(a), to_px(a, 0) + cv::Point(-8, 16), cv::FONT_HERSHEY_SIMPLEX, 0.35, {0, 0, 0});
  }
  for (int d = 0; d <= 4; ++d) {
    cv::line(img, to_px(0, d), to_px(360, d), {225, 225, 225});
    cv::putText(img, std::to_string(d), to_px(0, d) + cv::Point(-16, 4), cv::FONT_HERSHEY_SIMPLEX, 0.35, {0, 0, 0});
  }
  if (fp.method == FingerMethod::kThreshold) cv::line(img, to_px(0, fp.threshold), to_px(360, fp.threshold), {0, 160, 255});
  for (const FingerSegment& s : fingers) {
    for (int i = s.begin; i <= s.end; ++i) {
      cv::line(img, to_px(curve.AngleDeg(i), 0), to_px(curve.AngleDeg(i), curve.distance[i]), {200, 235, 200});
    }
  }
  for (size_t i = 1; i < curve.distance.size(); ++i) {
    if (!curve.filled[i] || !curve.filled[i - 1]) continue;
    cv::line(img, to_px(curve.AngleDeg(int(i) - 1), curve.distance[i - 1]), to_px(curve.AngleDeg(int(i)), curve.distance[i]),
             {120, 0, 0}, 1, cv::LINE_AA);
  }
  for (const FingerSegment& s : fingers) {
    cv::circle(img, to_px(curve.AngleDeg(s.tip), s.tip_distance), 4, {0, 0, 220}, cv::FILLED);
  }
  cv::putText(img, "angle from the wrist (deg) vs distance / palm radius; " + std::to_string(fingers.size()) + " fingers (" +
                       ToString(fp.method) + ")",
              {left, 14}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0});
  WriteImage(path, img);
}

void RunCurve(const CurveOptions& o, const GlobalOptions& g) {
  GestureClassifierParams params;
  ApplyFeatureOptions(o.features, params);
  GestureInput in;
  cv::Mat background;
  if (o.crop) {
    GestureSample s;
    s.id = o.image;
    s.hand_crop = o.image;
    const cv::Mat mask = ReadGestureCrop(s, o.features.crop_threshold);
    in = DescribeSilhouette(mask);
    cv::cvtColor(mask, background, cv::COLOR_GRAY2BGR);
  } else {
    RgbdFrame frame;
    const cv::Mat raw = ReadAnyDepth(o.image);
    frame.depth = raw;
    double max_value = 0;
    cv::minMaxLoc(raw, nullptr, &max_value);
    // An 8-bit depth image (widened to at most 256) is relative depth, as in the Senz3D set.
    frame.depth_unit_m = o.relative || max_value <= 256 ? 0 : o.depth_unit_m;
    frame.calibration = GenericCalibration(frame.depth.size(), frame.depth.size(), frame.depth_unit_m > 0 ? frame.depth_unit_m : 0.001);
    in = DescribeDepth(frame, o.features);
    cv::Mat d8;
    cv::normalize(frame.depth, d8, 0, 255, cv::NORM_MINMAX, CV_8U);
    cv::cvtColor(d8, background, cv::COLOR_GRAY2BGR);
  }
  const CenterDistanceCurve curve = ComputeCenterDistanceCurve(in.hand, params.curve);
  if (curve.empty()) throw Error("curve: no hand found in " + o.image);
  const std::vector<FingerSegment> fingers = FindFingers(curve, params.fingers);
  const std::vector<Fingertip> tips = MakeFingertips(curve, fingers, in.hand, in.depth);
  std::ostringstream csv;
  csv << "bin,angle_deg,image_angle_deg,distance_palm_radii,col,row,filled,finger\n";
  for (size_t i = 0; i < curve.distance.size(); ++i) {
    int finger = 0;
    for (size_t k = 0; k < fingers.size(); ++k) {
      if (int(i) >= fingers[k].begin && int(i) <= fingers[k].end) finger = int(k) + 1;
    }
    csv << i << "," << curve.AngleDeg(int(i)) << "," << curve.ImageAngleDeg(curve.AngleDeg(int(i))) << ","
        << curve.distance[i] << "," << curve.point_px[i].x << "," << curve.point_px[i].y << "," << int(curve.filled[i])
        << "," << finger << "\n";
  }
  const std::string csv_path = o.csv.empty() ? o.image + ".curve.csv" : o.csv;
  const std::string png_path = o.png.empty() ? o.image + ".curve.png" : o.png;
  WriteFileAtomically(csv_path, [&](const std::filesystem::path& tmp) { std::ofstream(tmp) << csv.str(); });
  PlotCurve(png_path, curve, fingers, params.fingers);
  if (!o.overlay.empty()) {
    // Small crops are drawn enlarged so the tips can be seen.
    const int k = std::max(1, 448 / std::max(1, background.cols));
    cv::Mat big;
    cv::resize(background, big, background.size() * k, 0, 0, cv::INTER_NEAREST);
    auto at = [&](cv::Point2d p) { return cv::Point(cvRound((p.x + 0.5) * k - 0.5), cvRound((p.y + 0.5) * k - 0.5)); };
    for (size_t i = 0; i < in.hand.contour.size(); ++i) {
      cv::line(big, at(in.hand.contour[i]), at(in.hand.contour[(i + 1) % in.hand.contour.size()]), {0, 200, 0}, 1);
    }
    cv::circle(big, at(in.hand.palm_center_px), int(std::lround(in.hand.palm_radius_px * k)), {255, 128, 0}, 1);
    if (in.hand.wrist_found) cv::line(big, at(in.hand.wrist_a_px), at(in.hand.wrist_b_px), {255, 0, 255}, 2);
    for (const Fingertip& t : tips) cv::circle(big, at(t.px), 3 + k, {0, 0, 255}, cv::FILLED);
    cv::putText(big, std::to_string(tips.size()) + " fingers", {4, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 255});
    WriteImage(o.overlay, big);
  }
  std::printf("%zu fingers (%s):", tips.size(), ToString(params.fingers.method).c_str());
  for (const Fingertip& t : tips) std::printf(" [px %.0f,%.0f angle %.0f length %.2f]", t.px.x, t.px.y, t.angle_deg, t.length);
  std::printf("\n");
  Note(g, "curve: " + csv_path + ", plot: " + png_path);
}

// ---- eval fingertips (synthetic) ----------------------------------------------------------------

struct TipOptions {
  int frames = 1000;
  int test_sequences = 50;    // the evaluation frames come from this many sequences (seeds seed, seed + 1, ...)
  int train_frames = 3600;    // rendered training frames in total
  int train_sequences = 1200; // ... from this many sequences (seeds train_seed, train_seed + 1, ...)
  int train_stride = 3;       // every this many frames of each
  uint64_t seed = 7;
  uint64_t train_seed = 0;  // 0 = seed + 1000003
  std::string pose = "free";
  double min_depth_m = 0.5, max_depth_m = 1.0;
  double tolerance_m = 0.015;
  double gesture_min_s = 0.4, gesture_max_s = 0.8;
  std::string classifier = "svm";
  bool json = false;
  std::string dump;  // folder for overlays of hands whose finger count is wrong
  FeatureOptions features;
};

struct SynthHand {
  GestureInput input;
  HandGroundTruth truth;
};

// Ground-truth hands left out of an evaluation, by reason.
struct SkippedHands {
  int transition = 0;  // in a gesture transition, tiny (< 50 px) or not described
  int unseen = 0;      // fewer than half of the hand's pixels have a depth reading
};

// Renders frames 0, stride, 2 stride, ... (`frames` of them) of the sequence drawn from `seed` and
// describes every hand not in a gesture transition that the sensor sees (from its ground-truth mask).
std::vector<SynthHand> RenderHands(const TipOptions& o, uint64_t seed, int frames, const GlobalOptions& g,
                                   SkippedHands* skipped, int stride = 1, bool progress = true) {
  SynthParams sp;
  sp.frames = std::max(1, frames * stride);
  sp.pose_mode = o.pose == "person" ? PoseMode::kPerson : PoseMode::kFree;
  sp.min_hand_depth_m = o.min_depth_m;
  sp.max_hand_depth_m = o.max_depth_m;
  sp.gesture_min_s = o.gesture_min_s;
  sp.gesture_max_s = o.gesture_max_s;
  sp.transition_s = std::min(sp.transition_s, 0.5 * o.gesture_min_s);
  const SynthSequence seq(sp, PresetCalibration(CameraPreset::kKinectV2), seed);
  std::vector<SynthHand> out;
  Progress p("rendering synthetic frames", frames, progress && !g.quiet);
  for (int i = 0; i < frames; ++i) {
    const SynthFrame f = seq.Render(i * stride);
    const HandDepth hd{f.frame.depth, f.frame.depth_unit_m, f.frame.calibration.depth};
    for (const HandGroundTruth& h : f.ground_truth.hands) {
      if (h.in_transition || h.mask_area_px < 50) {
        ++skipped->transition;
        continue;
      }
      const cv::Mat mask = f.hand_mask == h.id;
      const cv::Rect box = cv::boundingRect(mask);
      // A hand the sensor does not see: fewer than half of its pixels have a depth reading (on the
      // Kinect v2, a hand tilted towards the camera with its wrist at 0.5 m is nearer than the
      // range). Its ground-truth mask would still give a silhouette no segmenter could find.
      if (2 * cv::countNonZero(mask(box) & (f.frame.depth(box) > 0)) < cv::countNonZero(mask(box))) {
        ++skipped->unseen;
        continue;
      }
      const std::optional<HandObservation> obs = DescribeHand(mask(box), box, hd);
      if (!obs) {
        ++skipped->transition;
        continue;
      }
      out.push_back({GestureInput{*obs, hd}, h});
    }
    p.Update(i + 1);
  }
  p.Finish();
  return out;
}

// A fingertip the depth camera sees: visible (in the image, not occluded) and within the sensor's
// range (the Kinect v2 loses everything nearer than 0.5 m: a hand tilted towards the camera with its
// wrist at 0.5 m has its fingertips there).
bool Observable(const FingertipGroundTruth& g, const DepthNoiseParams& noise) {
  return g.visible && (!noise.enabled || (g.position_m[2] >= noise.min_range_m && g.position_m[2] <= noise.max_range_m));
}

// A detected tip at an extended fingertip that is not observable (hidden, outside the image or the
// sensor's range): within `tolerance` in 3D, or, without a depth for the tip, in the image at the
// truth's depth. Such a detection is neither right nor wrong (the truth does not ask for it).
bool AtUnobservableTip(const Fingertip& t, const HandGroundTruth& truth, const DepthNoiseParams& noise,
                       double tolerance, double fx) {
  for (const FingertipGroundTruth& g : truth.fingertips) {
    if (!g.extended || Observable(g, noise)) continue;
    if (std::isnan(t.m.x)) {
      if (g.position_m[2] > 0 && cv::norm(t.px - cv::Point2d(g.pixel.col, g.pixel.row)) <= tolerance * fx / g.position_m[2]) return true;
    } else if (cv::norm(cv::Vec3d(t.m.x, t.m.y, t.m.z) - g.position_m) <= tolerance) {
      return true;
    }
  }
  return false;
}

// How many test sequences there are: o.test_sequences, at most one per frame.
int TestSequences(const TipOptions& o) { return std::max(1, std::min(o.test_sequences, o.frames)); }

// The evaluation hands: o.frames consecutive frames split over TestSequences(o) sequences, seeds
// o.seed, o.seed + 1, ... (one sequence draws one hand pose; one sequence alone is one pose).
std::vector<SynthHand> RenderTestHands(const TipOptions& o, const GlobalOptions& g, SkippedHands* skipped) {
  const int sequences = TestSequences(o);
  if (sequences == 1) return RenderHands(o, o.seed, o.frames, g, skipped);
  std::vector<SynthHand> out;
  Progress p("rendering test sequences", sequences, !g.quiet);
  for (int k = 0; k < sequences; ++k) {
    const int frames = o.frames / sequences + (k < o.frames % sequences ? 1 : 0);
    std::vector<SynthHand> part = RenderHands(o, o.seed + uint64_t(k), frames, g, skipped, 1, false);
    out.insert(out.end(), std::make_move_iterator(part.begin()), std::make_move_iterator(part.end()));
    p.Update(k + 1);
  }
  p.Finish();
  return out;
}

// The spread of a set's hand poses, from the ground truth: the image angle of palm centre -> the mean
// of the four fingertips (45-degree bins, 0 = +x, 90 = up) and the palm depth range. One synthetic
// sequence holds one hand whose in-plane rotation, tilt and depth are drawn once per sequence.
std::string PoseSpread(const std::vector<SynthHand>& hands) {
  std::array<int, 8> bins{};
  double zmin = 1e9, zmax = -1e9;
  for (const SynthHand& sh : hands) {
    cv::Point2d tips(0, 0);
    for (int f = 1; f < kFingerCount; ++f) tips += cv::Point2d(sh.truth.fingertips[f].pixel.col, sh.truth.fingertips[f].pixel.row);
    tips *= 0.25;
    const cv::Point2d d = tips - cv::Point2d(sh.truth.palm_center_px.col, sh.truth.palm_center_px.row);
    double a = std::atan2(-d.y, d.x) * 180.0 / CV_PI;
    if (a < 0) a += 360;
    ++bins[static_cast<size_t>(std::min(7, int(a / 45)))];
    zmin = std::min(zmin, sh.truth.palm_center_m[2]);
    zmax = std::max(zmax, sh.truth.palm_center_m[2]);
  }
  std::string s = "hand angle per 45 deg:";
  for (int b : bins) s += " " + std::to_string(b);
  char buf[64];
  std::snprintf(buf, sizeof buf, "; palm depth %.2f..%.2f m", zmin, zmax);
  return s + buf;
}

void RunTips(const TipOptions& o, const GlobalOptions& g) {
  if (o.pose != "free" && o.pose != "person") throw UsageError("--pose must be free or person");
  // Made before the rendering, so that a folder that cannot be made fails now, not minutes later.
  if (!o.dump.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.dump, ec);
    if (ec) throw IoError("--dump: cannot make the folder " + o.dump + ": " + ec.message());
  }
  GestureClassifierParams params;
  ApplyFeatureOptions(o.features, params);
  const auto kinds = ParseClassifiers(o.classifier);
  params.kind = kinds.at(0);
  SkippedHands skipped;
  const std::vector<SynthHand> hands = RenderTestHands(o, g, &skipped);
  Note(g, "test set: " + PoseSpread(hands));
  int64_t tp = 0, fp = 0, fn = 0, count_ok = 0, clipped = 0, unobservable = 0;
  const DepthNoiseParams noise = SynthParams{}.noise;  // the test set's (RenderHands keeps the default)
  double ms = 0;
  std::map<int, std::array<int, 2>> count_table;  // truth count -> {ok, total}
  std::map<std::string, std::array<int, 2>> gesture_count_table;  // gesture -> {count ok, total}
  for (const SynthHand& sh : hands) {
    const auto t0 = Clock::now();
    const HandObservation h = AddFingertips(sh.input.hand, sh.input.depth, params.curve, params.fingers);
    ms += MsSince(t0);
    std::vector<cv::Vec3d> gt;
    int extended = 0;
    for (const FingertipGroundTruth& t : sh.truth.fingertips) {
      extended += t.extended;
      if (t.extended && Observable(t, noise)) gt.push_back(t.position_m);
    }
    std::vector<bool> used(gt.size(), false);
    for (const Fingertip& t : h.fingertips) {
      // A finger that leaves the image has no tip to match (its point is on the border).
      if (t.clipped) {
        ++clipped;
        continue;
      }
      int best = -1;
      double best_d = o.tolerance_m;
      for (size_t k = 0; k < gt.size(); ++k) {
        if (used[k] || std::isnan(t.m.x)) continue;
        const double d = cv::norm(cv::Vec3d(t.m.x, t.m.y, t.m.z) - gt[k]);
        if (d <= best_d) best_d = d, best = int(k);
      }
      if (best >= 0) {
        used[best] = true, ++tp;
      } else if (AtUnobservableTip(t, sh.truth, noise, o.tolerance_m, sh.input.depth.intrinsics.fx)) {
        ++unobservable;  // at an extended tip the truth does not ask for: not a false one
      } else {
        ++fp;
      }
    }
    for (bool u : used) fn += !u;
    count_ok += h.finger_count == extended;
    if (!o.dump.empty() && h.finger_count != extended) {
      const cv::Rect box = h.bbox_px;
      cv::Mat big;
      cv::Mat m3;
      cv::cvtColor(h.mask, m3, cv::COLOR_GRAY2BGR);
      const int k = std::max(1, 300 / std::max(1, box.height));
      cv::resize(m3, big, m3.size() * k, 0, 0, cv::INTER_NEAREST);
      auto at = [&](cv::Point2d p) { return cv::Point(cvRound((p.x - box.x + 0.5) * k), cvRound((p.y - box.y + 0.5) * k)); };
      cv::circle(big, at(h.palm_center_px), int(h.palm_radius_px * k), {255, 128, 0}, 1);
      for (const Fingertip& t : h.fingertips) cv::circle(big, at(t.px), 2 + k, {0, 0, 255}, cv::FILLED);
      for (const FingertipGroundTruth& t : sh.truth.fingertips) {
        if (t.extended) cv::circle(big, at({t.pixel.col, t.pixel.row}), 2 + k, {0, 200, 0}, 2);
      }
      WriteImage(o.dump + "/" + ToString(sh.truth.gesture) + "_" + std::to_string(&sh - hands.data()) + ".png", big);
    }
    count_table[extended][0] += h.finger_count == extended;
    count_table[extended][1] += 1;
    gesture_count_table[ToString(sh.truth.gesture)][0] += h.finger_count == extended;
    gesture_count_table[ToString(sh.truth.gesture)][1] += 1;
  }
  const double precision = tp + fp ? double(tp) / double(tp + fp) : 0;
  const double recall = tp + fn ? double(tp) / double(tp + fn) : 0;
  const double count_acc = hands.empty() ? 0 : double(count_ok) / double(hands.size());
  // Gestures: a classifier trained on a disjoint synthetic sequence.
  double gesture_acc = -1;
  std::map<std::string, std::array<int, 2>> gesture_table;  // gesture -> {classified ok, total}
  std::map<std::string, int> gesture_errors;                // "truth->predicted" -> count
  if (o.train_frames > 0) {
    // One synthetic sequence holds one hand whose in-plane rotation, tilt, depth and size are drawn
    // once (they only sway a little over time): a single training sequence teaches one pose. So the
    // training set comes from many short sequences, each from its own seed (none the test's), every
    // train_stride-th frame of each.
    SkippedHands skipped_train;
    std::vector<SynthHand> train;
    const uint64_t base = o.train_seed ? o.train_seed : o.seed + 1000003;
    const int sequences = std::max(1, std::min(o.train_sequences, o.train_frames));
    Progress p("rendering training sequences", sequences, !g.quiet);
    uint64_t seed = base;
    const uint64_t test_end = o.seed + uint64_t(TestSequences(o));
    for (int k = 0; k < sequences; ++k, ++seed) {
      if (seed >= o.seed && seed < test_end) seed = test_end;  // never a test sequence
      const int frames = o.train_frames / sequences + (k < o.train_frames % sequences ? 1 : 0);
      std::vector<SynthHand> part = RenderHands(o, seed, frames, g, &skipped_train, o.train_stride, false);
      train.insert(train.end(), std::make_move_iterator(part.begin()), std::make_move_iterator(part.end()));
      p.Update(k + 1);
    }
    p.Finish();
    std::vector<GestureFeatures> tf;
    std::vector<std::string> tl;
    for (const SynthHand& sh : train) {
      tf.push_back(ComputeGestureFeatures(sh.input, params));
      tl.push_back(ToString(sh.truth.gesture));
    }
    const GestureClassifier clf(TrainGestureClassifier(tf, tl, params));
    std::map<std::string, int> train_counts;
    for (const std::string& l : tl) ++train_counts[l];
    std::string summary;
    for (const auto& [l, n] : train_counts) summary += " " + l + " " + std::to_string(n);
    Note(g, "gesture training set (" + std::to_string(tl.size()) + " hands from " + std::to_string(sequences) +
                " sequences, seeds " + std::to_string(base) + ".." + std::to_string(seed - 1) + "):" + summary + "; " + PoseSpread(train));
    int ok = 0;
    for (const SynthHand& sh : hands) {
      const std::string truth = ToString(sh.truth.gesture);
      const std::string predicted = clf.Predict(sh.input).label;
      const bool hit = predicted == truth;
      ok += hit;
      if (!hit) ++gesture_errors[truth + "->" + predicted];
      gesture_table[truth][0] += hit;
      gesture_table[truth][1] += 1;
    }
    gesture_acc = hands.empty() ? 0 : double(ok) / double(hands.size());
  }
  if (o.json) {
    nlohmann::ordered_json j;
    j["frames"] = o.frames;
    j["test_sequences"] = TestSequences(o);
    j["seed"] = o.seed;
    j["hands"] = hands.size();
    j["skipped"] = skipped.transition;
    j["skipped_unseen"] = skipped.unseen;
    j["tips_clipped"] = clipped;
    j["tips_at_unobservable"] = unobservable;
    j["tip_precision"] = precision;
    j["tip_recall"] = recall;
    j["count_accuracy"] = count_acc;
    j["gesture_accuracy"] = gesture_acc;
    j["classifier"] = o.classifier;
    j["ms_per_hand_curve_tips"] = hands.empty() ? 0 : ms / double(hands.size());
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::printf("synthetic fingertips (%s, %d frames of %d sequences from seed %llu, %s pose %.2f..%.2f m, Kinect v2 noise): "
              "%zu hands, %d skipped (in transition or not described), %d not seen (under half of the hand has depth)\n",
              ToString(params.fingers.method).c_str(), o.frames, TestSequences(o),
              (unsigned long long)o.seed, o.pose.c_str(), o.min_depth_m, o.max_depth_m, hands.size(), skipped.transition, skipped.unseen);
  std::printf("tips: TP %lld FP %lld FN %lld  precision %.4f recall %.4f (within %.0f mm of an extended tip the sensor "
              "sees); not counted: %lld clipped by the image border, %lld at an extended tip it does not see\n",
              (long long)tp, (long long)fp, (long long)fn, precision, recall, o.tolerance_m * 1000, (long long)clipped,
              (long long)unobservable);
  std::printf("finger count accuracy %.4f;", count_acc);
  for (const auto& [k, v] : count_table) std::printf(" %d: %d/%d", k, v[0], v[1]);
  std::printf("\nfinger count by gesture:");
  for (const auto& [k, v] : gesture_count_table) std::printf(" %s %d/%d", k.c_str(), v[0], v[1]);
  std::printf("\n");
  if (gesture_acc >= 0) {
    std::printf("gesture by gesture:");
    for (const auto& [k, v] : gesture_table) std::printf(" %s %d/%d", k.c_str(), v[0], v[1]);
    std::printf("\ngesture errors (truth->predicted):");
    for (const auto& [k, v] : gesture_errors) std::printf(" %s %d", k.c_str(), v);
    std::printf("\n");
  }
  if (gesture_acc >= 0) std::printf("gesture accuracy (%s, trained on %d frames of %d other sequences) %.4f\n", o.classifier.c_str(), o.train_frames, std::max(1, std::min(o.train_sequences, o.train_frames)), gesture_acc);
  std::printf("curve + fingertips: %.3f ms per hand\n", hands.empty() ? 0 : ms / double(hands.size()));
}

}  // namespace

void AddGestureCommands(CLI::App& app, const GlobalOptions& g) {
  {
    auto o = std::make_shared<CurveOptions>();
    CLI::App* cmd = app.add_subcommand(
        "curve",
        "Write the centre-distance curve of the hand in one image (a depth frame: the nearest blob; or with --crop a "
        "hand silhouette) as CSV (bin, angle from the wrist, image angle, distance / palm radius, contour pixel, "
        "finger) and as a PNG plot, and print the fingertips. docs/gestures.md.");
    cmd->add_option("image", o->image, "Depth image (16-bit in --depth-unit, or 8-bit relative) or a silhouette with --crop")
        ->required()
        ->check(CLI::ExistingFile);
    cmd->add_flag("--crop", o->crop, "The image is a hand silhouette (> 127 = hand)");
    cmd->add_option("--depth-unit", o->depth_unit_m, "Metres per unit of a 16-bit depth image")->capture_default_str();
    cmd->add_flag("--relative", o->relative, "The depth is relative (not metric); implied for 8-bit depth images");
    cmd->add_option("--csv", o->csv, "CSV output (default IMAGE.curve.csv)");
    cmd->add_option("--png", o->png, "Plot output (default IMAGE.curve.png)");
    cmd->add_option("--overlay", o->overlay, "Also write the image with contour, palm circle and tips");
    AddFeatureOptions(*cmd, o->features);
    cmd->callback([o, &g] { RunCurve(*o, g); });
  }
  {
    auto o = std::make_shared<TrainOptions>();
    CLI::App* cmd = TrainCommand(app)->add_subcommand(
        "gestures",
        "Train a gesture classifier from a gesture manifest (id,subject,label,color,depth,hand_crop,depth_unit_m) "
        "and write it as YAML. Classifiers: femd (FEMD templates), tree (3D moments, CV-pruned tree), svm (HOG + "
        "curve, RBF SVM; the default, best on the real sets).");
    cmd->add_option("--manifest", o->manifest, "Training manifest")->required()->check(CLI::ExistingFile);
    cmd->add_option("--classifier", o->classifier, "femd, tree or svm")->capture_default_str();
    cmd->add_option("--out", o->out, "Model file (.yml or .json)")->required();
    cmd->add_option("--input", o->input, "depth (nearest blob of the depth frame) or hand_crop (the silhouettes)")
        ->capture_default_str();
    cmd->add_option("--seed", o->seed, "Seed (the tree's pruning folds)")->capture_default_str();
    AddFeatureOptions(*cmd, o->features);
    cmd->callback([o, &g] { RunTrain(*o, g); });
  }
  {
    auto o = std::make_shared<EvalOptions>();
    CLI::App* cmd = EvalCommand(app)->add_subcommand(
        "gestures",
        "Evaluate a gesture model on a manifest (or cross-validate classifiers inside one manifest with --protocol "
        "kfold): accuracy, per-class precision / recall / F1, macro-F1, the confusion matrix (text and PNG heat "
        "map), time per sample.");
    cmd->add_option("--model", o->model, "Model from `rgbdhand train gestures`")->check(CLI::ExistingFile);
    cmd->add_option("--manifest", o->manifest, "Test manifest")->required()->check(CLI::ExistingFile);
    cmd->add_option("--protocol", o->protocol, "holdout (with --model) or kfold")->capture_default_str();
    cmd->add_option("--folds", o->folds, "kfold: folds (stratified, seeded)")->capture_default_str();
    cmd->add_option("--classifier", o->classifier, "kfold: femd, tree, svm, a comma list, or all")->capture_default_str();
    cmd->add_option("--input", o->input, "depth or hand_crop")->capture_default_str();
    cmd->add_option("--seed", o->seed, "kfold: fold seed")->capture_default_str();
    cmd->add_option("--heatmap", o->heatmap, "Confusion heat map PNG (default MODEL.confusion.png or "
                                             "gestures-kfold-CLASSIFIER.confusion.png)");
    cmd->add_flag("--json", o->json, "Print a JSON object instead of the tables");
    AddFeatureOptions(*cmd, o->features);
    cmd->callback([o, &g] { RunEval(*o, g); });
  }
  {
    auto o = std::make_shared<TipOptions>();
    o->features.svm.align_axis = true;  // free pose: any in-plane rotation
    CLI::App* cmd = EvalCommand(app)->add_subcommand(
        "fingertips",
        "Fingertips, finger counts and gestures on synthetic Kinect v2 frames (noise on) from the ground-truth hand "
        "masks: tip precision / recall (a tip within --tolerance of an extended ground-truth tip that the sensor sees: "
        "in the image, not occluded, within its range; a tip clipped by the image border or at an extended tip the "
        "sensor does not see counts neither way), count accuracy, and the accuracy of a classifier trained on other "
        "synthetic sequences. Hands in a gesture transition, and hands with a depth reading on fewer than half of "
        "their pixels (nearer than the sensor's 0.5 m), are left out. docs/gestures.md.");
    cmd->add_option("--frames", o->frames, "Evaluation frames")->capture_default_str();
    cmd->add_option("--test-sequences", o->test_sequences,
                    "The evaluation frames come from this many sequences (seeds --seed, +1, ...), each drawing one hand "
                    "pose; 1 = one sequence, one pose (the measure before 2026-12-22)")
        ->check(CLI::Range(1, 100000))
        ->capture_default_str();
    cmd->add_option("--train-frames", o->train_frames,
                    "Rendered frames of the gesture training set in total; 0 = no gestures")
        ->capture_default_str();
    cmd->add_option("--train-sequences", o->train_sequences,
                    "Training frames come from this many sequences (seeds --train-seed, +1, ...; never a test sequence): "
                    "each sequence draws one hand pose")
        ->capture_default_str();
    cmd->add_option("--train-stride", o->train_stride, "Training: every this many frames of each sequence")
        ->check(CLI::Range(1, 1000))
        ->capture_default_str();
    cmd->add_option("--seed", o->seed, "First evaluation sequence seed")->capture_default_str();
    cmd->add_option("--train-seed", o->train_seed, "First training sequence seed; 0 = seed + 1000003")->capture_default_str();
    cmd->add_option("--pose", o->pose, "free (hand anywhere in the depth range) or person")->capture_default_str();
    cmd->add_option("--min-depth", o->min_depth_m, "free: nearest hand depth, m")->capture_default_str();
    cmd->add_option("--max-depth", o->max_depth_m, "free: farthest hand depth, m")->capture_default_str();
    cmd->add_option("--tolerance", o->tolerance_m, "Tip match distance, m")->capture_default_str();
    cmd->add_option("--gesture-min-s", o->gesture_min_s, "Shortest time a gesture is held, s (short: all gestures in fewer frames)")
        ->capture_default_str();
    cmd->add_option("--gesture-max-s", o->gesture_max_s, "Longest time a gesture is held, s")->capture_default_str();
    cmd->add_option("--classifier", o->classifier, "Gesture classifier: femd, tree or svm")->capture_default_str();
    cmd->add_flag("--json", o->json, "Print JSON");
    cmd->add_option("--dump", o->dump, "Write overlays of the hands whose finger count is wrong into this folder");
    AddFeatureOptions(*cmd, o->features);
    cmd->callback([o, &g] { RunTips(*o, g); });
  }
}

}  // namespace rgbdhand::cli
