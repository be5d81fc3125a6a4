// Per-pixel colour formulas of the skin methods, enum names and parameter validation.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>

#include "rgbdhand/error.h"
#include "rgbdhand/skin.h"
#include "skin/skin_internal.h"

namespace rgbdhand {

namespace {

struct MethodName {
  SkinMethod method;
  const char* name;
};
constexpr MethodName kMethodNames[] = {
    {SkinMethod::kHsv, "hsv"},           {SkinMethod::kYcbcr, "ycbcr"},
    {SkinMethod::kFix, "fix"},           {SkinMethod::kDistNorm, "distnorm"},
    {SkinMethod::kMaxMin, "maxmin"},     {SkinMethod::kFixHue, "fixhue"},
    {SkinMethod::kDistNormHue, "distnormhue"}, {SkinMethod::kMaxMinHue, "maxminhue"},
    {SkinMethod::kHistogram, "histogram"}, {SkinMethod::kForest, "forest"},
};

void CheckUnit(std::vector<std::string>& out, const char* name, double v) {
  if (!(v >= 0.0 && v <= 1.0)) out.push_back(std::string(name) + " must be in [0, 1] (got " + std::to_string(v) + ")");
}
void CheckOrder(std::vector<std::string>& out, const char* lo_name, double lo, const char* hi_name, double hi) {
  if (!(lo <= hi)) out.push_back(std::string(lo_name) + " must be <= " + hi_name);
}
void CheckKernel(std::vector<std::string>& out, const char* name, int k) {
  if (k < 0 || (k > 0 && k % 2 == 0)) out.push_back(std::string(name) + " must be 0 or odd and positive (got " + std::to_string(k) + ")");
}

}  // namespace

std::string ToString(SkinMethod method) {
  for (const MethodName& m : kMethodNames) {
    if (m.method == method) return m.name;
  }
  return "unknown";
}

SkinMethod SkinMethodFromString(const std::string& name) {
  std::string lower = name;
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  std::string known;
  for (const MethodName& m : kMethodNames) {
    if (lower == m.name) return m.method;
    known += (known.empty() ? "" : ", ") + std::string(m.name);
  }
  throw InvalidArgument("unknown skin method '" + name + "' (known: " + known + ")");
}

std::vector<SkinMethod> AllSkinMethods() {
  std::vector<SkinMethod> all;
  for (const MethodName& m : kMethodNames) all.push_back(m.method);
  return all;
}

bool IsDynamic(SkinMethod m) {
  return m == SkinMethod::kDistNorm || m == SkinMethod::kMaxMin || m == SkinMethod::kDistNormHue ||
         m == SkinMethod::kMaxMinHue;
}

bool NeedsModel(SkinMethod m) { return m == SkinMethod::kHistogram || m == SkinMethod::kForest; }

std::vector<std::string> HsvSkinParams::Validate() const {
  std::vector<std::string> out;
  CheckUnit(out, "hue_min", hue_min);
  CheckUnit(out, "hue_max", hue_max);
  CheckUnit(out, "sat_min", sat_min);
  CheckUnit(out, "sat_max", sat_max);
  CheckUnit(out, "val_min", val_min);
  CheckUnit(out, "val_max", val_max);
  CheckOrder(out, "hue_min", hue_min, "hue_max", hue_max);
  CheckOrder(out, "sat_min", sat_min, "sat_max", sat_max);
  CheckOrder(out, "val_min", val_min, "val_max", val_max);
  return out;
}

std::vector<std::string> YcbcrSkinParams::Validate() const {
  std::vector<std::string> out;
  const double det = cov_cb_cb * cov_cr_cr - cov_cb_cr * cov_cb_cr;
  if (!(cov_cb_cb > 0 && cov_cr_cr > 0 && det > 0)) out.push_back("the (Cb, Cr) covariance must be positive definite");
  if (!(threshold_start > 0 && threshold_start <= 1)) out.push_back("threshold_start must be in (0, 1]");
  if (!(threshold_min > 0 && threshold_min < threshold_start)) out.push_back("threshold_min must be in (0, threshold_start)");
  if (!(threshold_step > 0)) out.push_back("threshold_step must be > 0");
  else if (threshold_start - threshold_min < threshold_step) out.push_back("threshold_start - threshold_min must hold at least one step");
  return out;
}

std::vector<std::string> GreyErrorSkinParams::Validate() const {
  std::vector<std::string> out;
  CheckOrder(out, "fix_min", fix_min, "fix_max", fix_max);
  CheckUnit(out, "fixhue_min", fixhue_min);
  CheckUnit(out, "fixhue_max", fixhue_max);
  CheckOrder(out, "fixhue_min", fixhue_min, "fixhue_max", fixhue_max);
  if (!(w1 > 0)) out.push_back("w1 must be > 0");
  if (!(w2 > 0)) out.push_back("w2 must be > 0");
  if (min_sample_px < 1) out.push_back("min_sample_px must be >= 1");
  return out;
}

std::vector<std::string> HistogramSkinParams::Validate() const {
  if (!std::isfinite(theta)) return {"histogram theta must be finite"};
  return {};
}

std::vector<std::string> ForestSkinParams::Validate() const {
  std::vector<std::string> out;
  if (!(threshold > 0 && threshold < 1)) out.push_back("forest threshold must be in (0, 1)");
  if (grabcut_iterations < 0) out.push_back("grabcut_iterations must be >= 0");
  if (!(sure_skin > threshold && sure_skin <= 1)) out.push_back("sure_skin must be in (threshold, 1]");
  if (!(sure_background >= 0 && sure_background < threshold)) out.push_back("sure_background must be in [0, threshold)");
  if (!(adaptive_max == 0 || (adaptive_max > threshold && adaptive_max <= 0.99))) {
    out.push_back("forest adaptive_max must be 0 (off) or in (threshold, 0.99]");
  }
  return out;
}

std::vector<std::string> SkinPostParams::Validate() const {
  std::vector<std::string> out;
  CheckKernel(out, "open_px", open_px);
  CheckKernel(out, "close_px", close_px);
  if (!(min_blob_fraction >= 0 && min_blob_fraction < 1)) out.push_back("min_blob_fraction must be in [0, 1)");
  return out;
}

std::vector<std::string> SkinParams::Validate() const {
  std::vector<std::string> out;
  auto add = [&out](const std::vector<std::string>& v) { out.insert(out.end(), v.begin(), v.end()); };
  add(hsv.Validate());
  add(ycbcr.Validate());
  add(grey.Validate());
  add(histogram.Validate());
  add(forest.Validate());
  add(post.Validate());
  return out;
}

std::vector<std::string> SkinModel::Validate() const {
  std::vector<std::string> out;
  if (method != SkinMethod::kHistogram && method != SkinMethod::kForest) {
    out.push_back("a skin model's method must be histogram or forest (got " + ToString(method) + ")");
  }
  if (bins < 2 || bins > 256) out.push_back("bins must be in 2..256");
  // Only a valid bin count is cubed: a corrupt file's bins must not overflow (fuzzing).
  const int64_t n = bins >= 2 && bins <= 256 ? int64_t{bins} * bins * bins : -1;
  for (const cv::Mat* m : {&skin_prob, &nonskin_prob}) {
    if (m->type() != CV_32FC1 || static_cast<int64_t>(m->total()) != n) {
      out.push_back("histogram tables must be CV_32F with bins^3 entries");
      break;
    }
  }
  if (!(theta > 0) || !std::isfinite(theta)) out.push_back("theta must be > 0");
  if (method == SkinMethod::kForest && (forest.empty() || !forest->isTrained())) out.push_back("a forest model needs a trained forest");
  if (method == SkinMethod::kForest && (work_max_side < 16)) out.push_back("work_max_side must be >= 16");
  if (method == SkinMethod::kForest && !context.empty() && !context->isTrained()) out.push_back("the context stage is not trained");
  if (method != SkinMethod::kForest && !context.empty()) out.push_back("only a forest model has a context stage");
  return out;
}

std::vector<std::string> SkinTrainParams::Validate() const {
  std::vector<std::string> out;
  if (method != SkinMethod::kHistogram && method != SkinMethod::kForest) out.push_back("only histogram and forest can be trained");
  if (bins < 2 || bins > 256) out.push_back("bins must be in 2..256");
  if (samples_per_set < 100) out.push_back("samples_per_set must be >= 100");
  if (trees < 1) out.push_back("trees must be >= 1");
  if (max_depth < 1 || max_depth > 30) out.push_back("max_depth must be in 1..30");
  if (min_sample_count < 1) out.push_back("min_sample_count must be >= 1");
  if (work_max_side < 16) out.push_back("work_max_side must be >= 16");
  if (context && (context_folds < 2 || context_folds > 10)) out.push_back("context_folds must be in 2..10");
  return out;
}

cv::Vec3d SkinHsv(uint8_t r8, uint8_t g8, uint8_t b8) {
  const double r = r8 / 255.0, g = g8 / 255.0, b = b8 / 255.0;
  const double v = std::max({r, g, b});
  const double mn = std::min({r, g, b});
  const double d = v - mn;
  const double s = v > 0 ? d / v : 0.0;
  double h = 0.0;
  if (d > 0) {
    if (v == r) h = 60.0 * (g - b) / d;
    else if (v == g) h = 60.0 * (2.0 + (b - r) / d);
    else h = 60.0 * (4.0 + (r - g) / d);
    if (h < 0) h += 360.0;
  }
  h /= 360.0;
  if (h >= 1.0) h = 0.0;
  return {h, s, v};
}

cv::Vec3d SkinYcbcr(uint8_t r, uint8_t g, uint8_t b) {
  const double y = 16.0 + (65.738 * r + 129.057 * g + 25.06 * b) / 256.0;
  const double cb = 128.0 + (-37.945 * r - 74.494 * g + 112.43 * b) / 256.0;
  const double cr = 128.0 + (112.439 * r - 94.154 * g - 18.28 * b) / 256.0;
  return {y, cb, cr};
}

double GreyError(uint8_t r8, uint8_t g8, uint8_t b8) {
  const double r = r8 / 255.0, g = g8 / 255.0, b = b8 / 255.0;
  const double i = 0.298936021293775390 * r + 0.587043074451121360 * g + 0.140209042551032500 * b;
  return i - std::max(g, b);
}

double RotatedHue(double hue) { return hue >= 0.5 ? hue - 0.5 : hue + 0.5; }

namespace internal {

std::vector<double> AdaptiveThresholdSteps(double start, double min, double step) {
  std::vector<double> t;
  for (int k = 0;; ++k) {
    const double v = start - k * step;
    if (v < min - 1e-9) break;
    t.push_back(v);
  }
  return t;
}

double PickAdaptiveThreshold(const std::vector<double>& thresholds, const std::vector<double>& areas) {
  if (thresholds.size() < 2) return thresholds.empty() ? 0.5 : thresholds[0];
  size_t best = 1;
  double best_change = std::abs(areas[1] - areas[0]);
  for (size_t i = 2; i < thresholds.size(); ++i) {
    const double change = std::abs(areas[i] - areas[i - 1]);
    if (change < best_change) {
      best_change = change;
      best = i;
    }
  }
  return thresholds[best];
}

}  // namespace internal

double AdaptiveLikelihoodThreshold(const cv::Mat& likelihood, double start, double min, double step) {
  if (likelihood.empty() || likelihood.type() != CV_32FC1) {
    throw InvalidArgument("AdaptiveLikelihoodThreshold: likelihood must be a non-empty CV_32FC1 map");
  }
  if (!(step > 0) || !(start > min)) throw InvalidArgument("AdaptiveLikelihoodThreshold: need start > min and step > 0");
  const std::vector<double> t = internal::AdaptiveThresholdSteps(start, min, step);
  std::vector<double> areas(t.size(), 0.0);
  for (int r = 0; r < likelihood.rows; ++r) {
    const float* p = likelihood.ptr<float>(r);
    for (int c = 0; c < likelihood.cols; ++c) {
      for (size_t i = 0; i < t.size(); ++i) {
        if (p[c] >= t[i] - 1e-9) areas[i] += 1;
      }
    }
  }
  return internal::PickAdaptiveThreshold(t, areas);
}

cv::Rect NosePatch(const cv::Rect& face, double fraction) {
  const double w = face.width * fraction, h = face.height * fraction;
  const double cx = face.x + 0.5 * face.width, cy = face.y + 0.55 * face.height;
  return cv::Rect(int(std::lround(cx - w / 2)), int(std::lround(cy - h / 2)), std::max(1, int(std::lround(w))),
                  std::max(1, int(std::lround(h))));
}

// ---- Metrics ------------------------------------------------------------------------------------

SkinConfusion& SkinConfusion::operator+=(const SkinConfusion& o) {
  tp += o.tp;
  fp += o.fp;
  fn += o.fn;
  tn += o.tn;
  return *this;
}

namespace {
double Ratio(int64_t a, int64_t b) { return b > 0 ? double(a) / double(b) : 0.0; }
}  // namespace

double SkinConfusion::Precision() const { return Ratio(tp, tp + fp); }
double SkinConfusion::Recall() const { return Ratio(tp, tp + fn); }
double SkinConfusion::Specificity() const { return Ratio(tn, tn + fp); }
double SkinConfusion::Npv() const { return Ratio(tn, tn + fn); }
double SkinConfusion::Accuracy() const { return Ratio(tp + tn, tp + tn + fp + fn); }
double SkinConfusion::F1() const {
  if (tp + fp + fn == 0) return 1.0;
  return Ratio(2 * tp, 2 * tp + fp + fn);
}

SkinConfusion CompareSkinMasks(const cv::Mat& predicted, const cv::Mat& truth) {
  if (predicted.empty() || predicted.type() != CV_8UC1) throw InvalidArgument("CompareSkinMasks: predicted must be a non-empty CV_8UC1 mask");
  if (truth.empty() || truth.type() != CV_8UC1) throw InvalidArgument("CompareSkinMasks: truth must be a non-empty CV_8UC1 mask");
  if (predicted.size() != truth.size()) {
    throw InvalidArgument("CompareSkinMasks: mask sizes differ (predicted " + std::to_string(predicted.cols) + "x" +
                          std::to_string(predicted.rows) + ", truth " + std::to_string(truth.cols) + "x" +
                          std::to_string(truth.rows) + ")");
  }
  SkinConfusion m;
  for (int r = 0; r < truth.rows; ++r) {
    const uint8_t* p = predicted.ptr<uint8_t>(r);
    const uint8_t* t = truth.ptr<uint8_t>(r);
    for (int c = 0; c < truth.cols; ++c) {
      const bool ps = p[c] > 127, ts = t[c] > 127;
      m.tp += ps && ts;
      m.fp += ps && !ts;
      m.fn += !ps && ts;
      m.tn += !ps && !ts;
    }
  }
  return m;
}

}  // namespace rgbdhand
