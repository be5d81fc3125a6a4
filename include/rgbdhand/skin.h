#pragma once

/// \file skin.h  (target rgbdhand::rgbdhand)
/// Skin detection in colour images: every method of issue 4 behind one interface.
///
/// Methods (docs/skin.md gives the formulas, defaults and sources):
///  - kHsv          fixed band on the HSV hue (fusion paper), optional S and V limits.
///  - kYcbcr        Gaussian likelihood over (Cb, Cr) with the adaptive threshold (fusion paper).
///  - kFix          grey-scale error e = I - max(G, B) in a fixed range (pointing paper, Cheddad et al.).
///  - kDistNorm     e in [mu - w1 sigma, mu + w2 sigma] of a skin sample (face or user region).
///  - kMaxMin       e in [w1 min e, w2 max e] of the sample.
///  - kFixHue, kDistNormHue, kMaxMinHue: the same three ranges on the rotated hue.
///  - kHistogram    Bayesian RGB histogram, P(c|skin) / P(c|non-skin) >= theta (Jones and Rehg).
///  - kForest       trained random forest over colour, neighbourhood and per-image adapted cues.
///
/// Usage: build a SkinDetector once (it computes the per-colour lookup tables), then call Detect()
/// on every frame. The detector is immutable and may be shared between threads.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/ml.hpp>

namespace rgbdhand {

enum class SkinMethod {
  kHsv,
  kYcbcr,
  kFix,
  kDistNorm,
  kMaxMin,
  kFixHue,
  kDistNormHue,
  kMaxMinHue,
  kHistogram,
  kForest,
};

/// "hsv", "ycbcr", "fix", "distnorm", "maxmin", "fixhue", "distnormhue", "maxminhue", "histogram", "forest".
std::string ToString(SkinMethod method);
/// Inverse of ToString (case-insensitive). \throws InvalidArgument naming the known methods.
SkinMethod SkinMethodFromString(const std::string& name);
/// All methods in the order above.
std::vector<SkinMethod> AllSkinMethods();
/// True for the methods that need a skin sample (face or region): distnorm, maxmin and their hue forms.
bool IsDynamic(SkinMethod method);
/// True for the methods that need a trained SkinModel: histogram, forest.
bool NeedsModel(SkinMethod method);

/// HSV band. H normalised to [0, 1); S = (V - min) / V; V = max(R, G, B) / 255. Bounds inclusive.
struct HsvSkinParams {
  double hue_min = 0.03;   ///< [0, 1]; the fusion paper's band is 0.03 .. 0.128.
  double hue_max = 0.128;  ///< [0, 1], >= hue_min.
  double sat_min = 0.0;    ///< [0, 1]
  double sat_max = 1.0;    ///< [0, 1]
  double val_min = 0.0;    ///< [0, 1]
  double val_max = 1.0;    ///< [0, 1]
  std::vector<std::string> Validate() const;
};

/// Gaussian over (Cb, Cr) (issue 4's BT.601 conversion) and the adaptive threshold.
/// The likelihood is exp(-0.5 d^2), d the Mahalanobis distance, so it lies in [0, 1].
struct YcbcrSkinParams {
  double mean_cb = 117.4361;  ///< Default Gaussian: the widely circulated single-Gaussian skin model.
  double mean_cr = 156.5599;
  double cov_cb_cb = 160.1301;
  double cov_cb_cr = 12.1430;
  double cov_cr_cr = 299.4574;
  double threshold_start = 0.65;  ///< Adaptive threshold: first (highest) threshold, (0, 1].
  double threshold_min = 0.05;    ///< Last (lowest) threshold, (0, threshold_start).
  double threshold_step = 0.1;    ///< Equal decrement, > 0.
  std::vector<std::string> Validate() const;
};

/// The grey-scale error family. e = I - max(G, B) with I = 0.298936 R + 0.587043 G + 0.140209 B,
/// channels in [0, 1]; the hue forms use newhue = hue - 0.5 (hue >= 0.5) or hue + 0.5.
struct GreyErrorSkinParams {
  double fix_min = 0.02511;     ///< kFix range (Cheddad et al. 2009, used by the pointing paper).
  double fix_max = 0.1177;
  double fixhue_min = 0.47;     ///< kFixHue range on the rotated hue: hue 0.97 .. 0.128 mapped mid-scale.
  double fixhue_max = 0.628;
  double w1 = 1.0;              ///< Lower weight of the dynamic ranges, > 0 (the study sweeps 0.1 .. 4).
  double w2 = 1.0;              ///< Upper weight, > 0.
  int min_sample_px = 20;       ///< A sample with fewer pixels is refused.
  std::vector<std::string> Validate() const;
};

/// Bayesian histogram decision threshold (the bin count is a property of the trained model).
struct HistogramSkinParams {
  /// Skin where P(c|skin) / P(c|non-skin) >= theta. <= 0 means the theta stored in the model
  /// (chosen at training time for the best F1 on the training pixels).
  double theta = 0.0;
  std::vector<std::string> Validate() const;
};

/// Random-forest decision.
struct ForestSkinParams {
  double threshold = 0.5;  ///< Skin where the forest's mean vote >= threshold, (0, 1).
  /// Per-image refinement by GrabCut (colour GMMs fitted to this image + graph-cut smoothing),
  /// started from the forest's votes: >= sure_skin is fixed skin, < sure_background fixed
  /// background, the rest "probably" skin or background by `threshold`. 0 iterations disables it.
  int grabcut_iterations = 3;
  double sure_skin = 0.9;        ///< (threshold, 1]
  double sure_background = 0.1;  ///< [0, threshold)
  /// Per-image threshold, off when 0: the adaptive rule of `ycbcr` (AdaptiveLikelihoodThreshold) on
  /// this image's votes, from adaptive_max down to `threshold` in steps of 0.05, so the threshold only
  /// rises (sure_skin and sure_background move out of its way). It drops plain walls and backdrops
  /// whose votes sit in a band of their own (single-stage forest, ECU: F1 0.743 -> 0.788) but costs close-ups recall
  /// (SFA 0.889 -> 0.862, Abdomen 0.863 -> 0.681), so it is off by default (docs/skin.md).
  /// 0 or in (threshold, 0.99].
  double adaptive_max = 0;
  std::vector<std::string> Validate() const;
};

/// Noise reduction applied to every method's raw mask.
struct SkinPostParams {
  int open_px = 3;                    ///< Opening (ellipse) diameter; 0 disables. Odd or 0.
  int close_px = 5;                   ///< Closing diameter; 0 disables. Odd or 0.
  double min_blob_fraction = 0.0005;  ///< Blobs smaller than this fraction of the image are removed, [0, 1).
  std::vector<std::string> Validate() const;
};

struct SkinParams {
  SkinMethod method = SkinMethod::kHsv;
  HsvSkinParams hsv;
  YcbcrSkinParams ycbcr;
  GreyErrorSkinParams grey;
  HistogramSkinParams histogram;
  ForestSkinParams forest;
  SkinPostParams post;
  std::vector<std::string> Validate() const;
};

/// What `train skin` produces. A model file carries `method` (histogram or forest); a forest model
/// also holds the histogram its features use, so it can serve kHistogram as well.
struct SkinModel {
  SkinMethod method = SkinMethod::kHistogram;
  int bins = 32;  ///< Bins per channel of the RGB histogram, 2..256.
  /// P(c|skin) and P(c|non-skin): CV_32F, bins^3 x 1, index (b * bins + g) * bins + r, each summing to 1.
  cv::Mat skin_prob;
  cv::Mat nonskin_prob;
  double theta = 1.0;  ///< Decision ratio chosen at training time.
  /// kForest only: the trained regression forest (mean vote = skin probability); null otherwise.
  cv::Ptr<cv::ml::RTrees> forest;
  /// kForest, optional: the auto-context stage, a forest over the first stage's features and cues
  /// read off its probabilities around each pixel (docs/skin.md); null for a single-stage model.
  cv::Ptr<cv::ml::RTrees> context;
  int work_max_side = 320;  ///< kForest: images are classified at this longest side, then upsampled.
  std::vector<std::string> Validate() const;
};

/// Where the dynamic methods take their skin sample from (image coordinates).
struct SkinSample {
  std::optional<cv::Rect> region;  ///< Must lie inside the image and be non-empty.
};

/// The central nose patch of a detected face: a box of `fraction` of the face's width and height,
/// centred at (0.5, 0.55) of the face (just below the eyes, where there is no hair or background).
cv::Rect NosePatch(const cv::Rect& face, double fraction = 0.25);

struct SkinResult {
  cv::Mat mask;  ///< CV_8UC1, 255 = skin, the input's size.
  /// kYcbcr: the adaptive threshold chosen; dynamic methods: the lower bound of the range; else NaN.
  double threshold_low = 0.0;
  double threshold_high = 0.0;  ///< Dynamic methods: the upper bound of the range.
};

/// Training inputs: one list per data set (manifest), so that every set weighs the same.
struct SkinTrainingImage {
  cv::Mat bgr;   ///< CV_8UC3
  cv::Mat mask;  ///< CV_8UC1, same size, skin where > 127
  std::optional<cv::Rect> sample;  ///< Optional face (nose patch) sample; the forest uses it when present.
};

struct SkinTrainParams {
  SkinMethod method = SkinMethod::kForest;  ///< kHistogram or kForest.
  int bins = 32;                            ///< Histogram bins per channel, 2..256.
  int samples_per_set = 60000;              ///< Forest: pixels sampled from each set (spread over its images).
  int trees = 40;                           ///< Forest size, >= 1.
  int max_depth = 14;                       ///< Tree depth, 1..30.
  int min_sample_count = 20;                ///< Smallest node the forest splits.
  int work_max_side = 320;                  ///< Longest side images are resized to for features.
  uint64_t seed = 1;                        ///< Pixel sampling and forest randomness.
  /// Forest: train the auto-context second stage. Its training probabilities come from first-stage
  /// forests trained without the image's fold (`context_folds` of them, 2..10).
  bool context = true;
  int context_folds = 2;
  std::vector<std::string> Validate() const;
};

/// Progress callback for training: (done, total) in images; may be empty.
using SkinProgress = std::function<void(int64_t, int64_t)>;

/// Trains a histogram or forest model. Each inner vector is one data set; images may differ in size.
/// The histogram counts are normalised per set before they are averaged.
/// \throws InvalidArgument on invalid params, empty sets, wrong types or mask size mismatches.
SkinModel TrainSkinModel(const std::vector<std::vector<SkinTrainingImage>>& sets, const SkinTrainParams& params,
                         const SkinProgress& progress = {});

/// A configured skin classifier. Construction computes the per-colour lookup tables (a 16 MB table
/// for each rule, about 30 ms); Detect() is then a table look-up per pixel plus post-processing.
class SkinDetector {
 public:
  /// \throws InvalidArgument on invalid params, or when `params.method` needs a model and `model`
  /// is null or of the wrong kind (a histogram model cannot serve kForest).
  explicit SkinDetector(const SkinParams& params, std::shared_ptr<const SkinModel> model = nullptr);
  ~SkinDetector();
  SkinDetector(const SkinDetector&);
  SkinDetector& operator=(const SkinDetector&);

  /// \param bgr     CV_8UC3, may be an ROI view; never modified.
  /// \param sample  The skin sample for the dynamic methods; the forest uses it when given (its
  ///                per-image cues then come from the face instead of the histogram's confident pixels).
  /// \throws InvalidArgument on a wrong image type, or when a dynamic method has no sample region,
  /// a region outside the image, or a sample of fewer than min_sample_px pixels.
  SkinResult Detect(const cv::Mat& bgr, const SkinSample& sample = {}) const;

  /// The per-pixel colour decision only (no noise reduction), for the fixed-rule methods hsv, fix,
  /// fixhue and histogram: a table look-up per pixel. \throws InvalidArgument for other methods.
  cv::Mat ClassifyPixels(const cv::Mat& bgr) const;

  /// The same detector with other dynamic weights (shares the tables; used by the w1/w2 sweep).
  SkinDetector WithWeights(double w1, double w2) const;

  const SkinParams& params() const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
  SkinParams params_;
};

// ---- Per-pixel formulas (exposed for tests and documentation) ---------------------------------

/// HSV of one 8-bit pixel: h in [0, 1), s and v in [0, 1].
cv::Vec3d SkinHsv(uint8_t r, uint8_t g, uint8_t b);
/// Issue 4's (Y, Cb, Cr) of one pixel.
cv::Vec3d SkinYcbcr(uint8_t r, uint8_t g, uint8_t b);
/// The grey-scale error e = I - max(G, B), channels scaled to [0, 1].
double GreyError(uint8_t r, uint8_t g, uint8_t b);
/// newhue = hue - 0.5 if hue >= 0.5 else hue + 0.5.
double RotatedHue(double hue);

/// The adaptive threshold on a likelihood map (CV_32FC1 in [0, 1]): thresholds start, start - step,
/// ... down to >= min; area(t) = pixels with likelihood >= t; returns the lower threshold of the
/// adjacent pair whose areas differ least (the first such pair on ties).
double AdaptiveLikelihoodThreshold(const cv::Mat& likelihood, double start, double min, double step);

// ---- Metrics ------------------------------------------------------------------------------------

struct SkinConfusion {
  int64_t tp = 0, fp = 0, fn = 0, tn = 0;
  SkinConfusion& operator+=(const SkinConfusion& o);
  double Precision() const;    ///< PPV = TP / (TP + FP); 0 when undefined.
  double Recall() const;       ///< TPR = TP / (TP + FN)
  double Specificity() const;  ///< SPC = TN / (TN + FP)
  double Npv() const;          ///< NPV = TN / (TN + FN)
  double Accuracy() const;     ///< (TP + TN) / all
  double F1() const;           ///< 2 TP / (2 TP + FP + FN); 1 when there is no skin and none is predicted.
};

/// Counts a predicted mask against ground truth (both CV_8UC1, same size, skin where > 127).
SkinConfusion CompareSkinMasks(const cv::Mat& predicted, const cv::Mat& truth);

}  // namespace rgbdhand
