// SkinDetector: lookup tables computed once, then per-pixel look-ups, sample statistics and
// noise reduction.

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "internal/rng.h"
#include "rgbdhand/error.h"
#include "rgbdhand/skin.h"
#include "skin/skin_internal.h"

namespace rgbdhand {

namespace {

constexpr uint32_t kColours = 1u << 24;
// Quantisation of the grey-scale error for the dynamic tables: code c stands for
// kErrorMin + c * kErrorStep (step 0.00196, so a range bound is resolved to within 0.001).
constexpr double kErrorMin = -0.25;
constexpr double kErrorStep = 0.5 / 255.0;

// Fills the 2^24 table in parallel slabs of one blue value each (OpenCV's thread pool).
template <typename F>
std::vector<uint8_t> BuildTable(F&& f) {
  std::vector<uint8_t> t(kColours);
  cv::parallel_for_(cv::Range(0, 256), [&t, &f](const cv::Range& range) {
    for (int b = range.start; b < range.end; ++b) {
      uint8_t* slab = t.data() + (size_t(b) << 16);
      for (int g = 0; g < 256; ++g) {
        for (int r = 0; r < 256; ++r) slab[(g << 8) | r] = f(uint8_t(r), uint8_t(g), uint8_t(b));
      }
    }
  });
  return t;
}

bool UsesHue(SkinMethod m) {
  return m == SkinMethod::kFixHue || m == SkinMethod::kDistNormHue || m == SkinMethod::kMaxMinHue;
}

double ErrorFeature(SkinMethod m, uint8_t r, uint8_t g, uint8_t b) {
  return UsesHue(m) ? RotatedHue(SkinHsv(r, g, b)[0]) : GreyError(r, g, b);
}

uint8_t FeatureCode(SkinMethod m, double v) {
  if (UsesHue(m)) return uint8_t(std::clamp(std::lround(v * 255.0), 0L, 255L));
  return uint8_t(std::clamp(std::lround((v - kErrorMin) / kErrorStep), 0L, 255L));
}

double CodeValue(SkinMethod m, int c) { return UsesHue(m) ? c / 255.0 : kErrorMin + c * kErrorStep; }
double CodeStep(SkinMethod m) { return UsesHue(m) ? 1 / 255.0 : kErrorStep; }

cv::Mat PostProcess(const cv::Mat& raw, const SkinPostParams& p) {
  cv::Mat mask = raw;
  if (p.open_px > 1) {
    cv::morphologyEx(mask, mask, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(p.open_px, p.open_px)));
  }
  if (p.close_px > 1) {
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(p.close_px, p.close_px)));
  }
  const double min_area = p.min_blob_fraction * double(mask.total());
  if (min_area >= 1.0) {
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
    std::vector<uint8_t> keep(n, 0);
    for (int i = 1; i < n; ++i) keep[i] = stats.at<int>(i, cv::CC_STAT_AREA) >= min_area ? 255 : 0;
    cv::Mat out(mask.size(), CV_8UC1);
    for (int r = 0; r < mask.rows; ++r) {
      const int* l = labels.ptr<int>(r);
      uint8_t* o = out.ptr<uint8_t>(r);
      for (int c = 0; c < mask.cols; ++c) o[c] = keep[l[c]];
    }
    mask = out;
  }
  return mask;
}

// GrabCut from the forest's votes; returns a map that is 1 where GrabCut says skin, else 0, or
// `prob` unchanged when the image has too few pixels of either kind to fit its colour models.
cv::Mat RefineByGrabCut(const cv::Mat& bgr, const cv::Mat& prob, const ForestSkinParams& p) {
  cv::Mat gc(prob.size(), CV_8UC1);
  int fg = 0, bg = 0;
  for (int r = 0; r < prob.rows; ++r) {
    const float* v = prob.ptr<float>(r);
    uint8_t* o = gc.ptr<uint8_t>(r);
    for (int c = 0; c < prob.cols; ++c) {
      if (v[c] >= p.sure_skin) o[c] = cv::GC_FGD;
      else if (v[c] >= p.threshold) o[c] = cv::GC_PR_FGD;
      else if (v[c] >= p.sure_background) o[c] = cv::GC_PR_BGD;
      else o[c] = cv::GC_BGD;
      (v[c] >= p.threshold ? fg : bg)++;
    }
  }
  if (fg < 50 || bg < 50) return prob;
  cv::Mat bgd_model, fgd_model;
  cv::Mat work = bgr.isContinuous() ? bgr : bgr.clone();
  const internal::ScopedTheRng rng_scope(1);  // GrabCut's k-means start: the same mask every call
  cv::grabCut(work, gc, cv::Rect(), bgd_model, fgd_model, p.grabcut_iterations, cv::GC_INIT_WITH_MASK);
  cv::Mat out(prob.size(), CV_32F);
  for (int r = 0; r < gc.rows; ++r) {
    const uint8_t* g = gc.ptr<uint8_t>(r);
    float* o = out.ptr<float>(r);
    for (int c = 0; c < gc.cols; ++c) o[c] = (g[c] == cv::GC_FGD || g[c] == cv::GC_PR_FGD) ? 1.f : 0.f;
  }
  return out;
}

}  // namespace

namespace internal {

cv::Mat ApplyColourTable(const cv::Mat& bgr, const std::vector<uint8_t>& table) {
  cv::Mat out(bgr.size(), CV_8UC1);
  const uint8_t* t = table.data();
  for (int r = 0; r < bgr.rows; ++r) {
    const uint8_t* p = bgr.ptr<uint8_t>(r);
    uint8_t* o = out.ptr<uint8_t>(r);
    for (int c = 0; c < bgr.cols; ++c) o[c] = t[ColourIndex(p + 3 * c)];
  }
  return out;
}

ForestSkinParams ForestParamsForImage(const cv::Mat& votes, const ForestSkinParams& p) {
  if (p.adaptive_max <= 0) return p;
  ForestSkinParams out = p;
  out.threshold = AdaptiveLikelihoodThreshold(votes, p.adaptive_max, p.threshold, 0.05);
  out.sure_skin = std::max(p.sure_skin, std::min(1.0, out.threshold + 0.01));
  out.sure_background = std::min(p.sure_background, out.threshold - 0.01);
  return out;
}

cv::Mat HistogramLogRatio(const SkinModel& model) {
  const int n = model.bins * model.bins * model.bins;
  cv::Mat out(n, 1, CV_32F);
  // A floor well below one pixel's share keeps empty bins finite.
  const float eps = 1e-7f;
  for (int i = 0; i < n; ++i) {
    const float s = model.skin_prob.ptr<float>()[i], ns = model.nonskin_prob.ptr<float>()[i];
    out.at<float>(i) = std::clamp(std::log((s + eps) / (ns + eps)), -10.0f, 10.0f);
  }
  return out;
}

}  // namespace internal

struct SkinDetector::Impl {
  std::vector<uint8_t> table;  // binary (fixed rules), feature code (dynamic) or likelihood*255 (ycbcr)
  std::shared_ptr<const SkinModel> model;
  cv::Mat log_ratio;  // forest
};

SkinDetector::SkinDetector(const SkinParams& params, std::shared_ptr<const SkinModel> model) : params_(params) {
  ThrowIfInvalid(params.Validate(), "SkinDetector");
  auto impl = std::make_shared<Impl>();
  const SkinMethod m = params.method;
  if (NeedsModel(m)) {
    if (!model) throw InvalidArgument("SkinDetector: method " + ToString(m) + " needs a trained model (--model)");
    ThrowIfInvalid(model->Validate(), "SkinDetector: model");
    if (m == SkinMethod::kForest && model->method != SkinMethod::kForest) {
      throw InvalidArgument("SkinDetector: method forest needs a forest model, got a " + ToString(model->method) + " model");
    }
    impl->model = model;
  }
  switch (m) {
    case SkinMethod::kHsv: {
      const HsvSkinParams h = params.hsv;
      impl->table = BuildTable([&h](uint8_t r, uint8_t g, uint8_t b) -> uint8_t {
        const cv::Vec3d v = SkinHsv(r, g, b);
        return v[0] >= h.hue_min && v[0] <= h.hue_max && v[1] >= h.sat_min && v[1] <= h.sat_max &&
                       v[2] >= h.val_min && v[2] <= h.val_max
                   ? 255
                   : 0;
      });
      break;
    }
    case SkinMethod::kYcbcr: {
      const YcbcrSkinParams y = params.ycbcr;
      const double det = y.cov_cb_cb * y.cov_cr_cr - y.cov_cb_cr * y.cov_cb_cr;
      const double i00 = y.cov_cr_cr / det, i01 = -y.cov_cb_cr / det, i11 = y.cov_cb_cb / det;
      impl->table = BuildTable([&](uint8_t r, uint8_t g, uint8_t b) -> uint8_t {
        const cv::Vec3d v = SkinYcbcr(r, g, b);
        const double dcb = v[1] - y.mean_cb, dcr = v[2] - y.mean_cr;
        const double d2 = i00 * dcb * dcb + 2 * i01 * dcb * dcr + i11 * dcr * dcr;
        return uint8_t(std::lround(255.0 * std::exp(-0.5 * d2)));
      });
      break;
    }
    case SkinMethod::kFix:
    case SkinMethod::kFixHue: {
      const bool hue = m == SkinMethod::kFixHue;
      const double lo = hue ? params.grey.fixhue_min : params.grey.fix_min;
      const double hi = hue ? params.grey.fixhue_max : params.grey.fix_max;
      impl->table = BuildTable([&](uint8_t r, uint8_t g, uint8_t b) -> uint8_t {
        const double e = ErrorFeature(m, r, g, b);
        return e >= lo && e <= hi ? 255 : 0;
      });
      break;
    }
    case SkinMethod::kDistNorm:
    case SkinMethod::kMaxMin:
    case SkinMethod::kDistNormHue:
    case SkinMethod::kMaxMinHue:
      impl->table = BuildTable([&](uint8_t r, uint8_t g, uint8_t b) { return FeatureCode(m, ErrorFeature(m, r, g, b)); });
      break;
    case SkinMethod::kHistogram: {
      const SkinModel& hm = *impl->model;
      const double theta = params.histogram.theta > 0 ? params.histogram.theta : hm.theta;
      const int bins = hm.bins;
      std::vector<uint8_t> per_bin(size_t(bins) * bins * bins);
      for (size_t i = 0; i < per_bin.size(); ++i) {
        const double s = hm.skin_prob.ptr<float>()[i], ns = hm.nonskin_prob.ptr<float>()[i];
        per_bin[i] = s > 0 && s >= theta * ns ? 255 : 0;
      }
      impl->table = BuildTable([&](uint8_t r, uint8_t g, uint8_t b) {
        return per_bin[(size_t(internal::Bin(b, bins)) * bins + internal::Bin(g, bins)) * bins + internal::Bin(r, bins)];
      });
      break;
    }
    case SkinMethod::kForest:
      impl->log_ratio = internal::HistogramLogRatio(*impl->model);
      break;
  }
  impl_ = impl;
}

SkinDetector::~SkinDetector() = default;
SkinDetector::SkinDetector(const SkinDetector&) = default;
SkinDetector& SkinDetector::operator=(const SkinDetector&) = default;

const SkinParams& SkinDetector::params() const { return params_; }

SkinDetector SkinDetector::WithWeights(double w1, double w2) const {
  SkinDetector copy(*this);
  copy.params_.grey.w1 = w1;
  copy.params_.grey.w2 = w2;
  ThrowIfInvalid(copy.params_.Validate(), "SkinDetector::WithWeights");
  return copy;
}

cv::Mat SkinDetector::ClassifyPixels(const cv::Mat& bgr) const {
  internal::RequireType(bgr, CV_8UC3, "SkinDetector::ClassifyPixels", "bgr");
  const SkinMethod m = params_.method;
  if (m != SkinMethod::kHsv && m != SkinMethod::kFix && m != SkinMethod::kFixHue && m != SkinMethod::kHistogram) {
    throw InvalidArgument("SkinDetector::ClassifyPixels: " + ToString(m) + " is not a fixed per-pixel rule");
  }
  return internal::ApplyColourTable(bgr, impl_->table);
}

SkinResult SkinDetector::Detect(const cv::Mat& bgr, const SkinSample& sample) const {
  internal::RequireType(bgr, CV_8UC3, "SkinDetector::Detect", "bgr");
  const SkinMethod m = params_.method;
  SkinResult result;
  result.threshold_low = result.threshold_high = std::numeric_limits<double>::quiet_NaN();
  cv::Mat raw;
  switch (m) {
    case SkinMethod::kHsv:
    case SkinMethod::kFix:
    case SkinMethod::kFixHue:
    case SkinMethod::kHistogram:
      raw = internal::ApplyColourTable(bgr, impl_->table);
      break;
    case SkinMethod::kYcbcr: {
      // One pass: likelihood code per pixel and its histogram (4 interleaved counters).
      cv::Mat code(bgr.size(), CV_8UC1);
      std::vector<uint32_t> counts(4 * 256, 0);
      const uint8_t* table = impl_->table.data();
      for (int r = 0; r < bgr.rows; ++r) {
        const uint8_t* p = bgr.ptr<uint8_t>(r);
        uint8_t* o = code.ptr<uint8_t>(r);
        for (int c = 0; c < bgr.cols; ++c) {
          const uint8_t v = table[internal::ColourIndex(p + 3 * c)];
          o[c] = v;
          ++counts[((c & 3) << 8) | v];
        }
      }
      std::vector<double> hist(256, 0.0);
      for (int k = 0; k < 256; ++k) hist[k] = double(counts[k]) + counts[256 + k] + counts[512 + k] + counts[768 + k];
      const YcbcrSkinParams& y = params_.ycbcr;
      const std::vector<double> t = internal::AdaptiveThresholdSteps(y.threshold_start, y.threshold_min, y.threshold_step);
      std::vector<double> areas;
      for (double ti : t) {
        double a = 0;
        for (int c = 0; c < 256; ++c) a += c / 255.0 >= ti - 1e-9 ? hist[c] : 0.0;
        areas.push_back(a);
      }
      const double chosen = internal::PickAdaptiveThreshold(t, areas);
      result.threshold_low = chosen;
      cv::Mat lut(1, 256, CV_8U);
      for (int c = 0; c < 256; ++c) lut.at<uint8_t>(c) = c / 255.0 >= chosen - 1e-9 ? 255 : 0;
      cv::LUT(code, lut, raw);
      break;
    }
    case SkinMethod::kDistNorm:
    case SkinMethod::kMaxMin:
    case SkinMethod::kDistNormHue:
    case SkinMethod::kMaxMinHue: {
      if (!sample.region) {
        throw InvalidArgument("SkinDetector::Detect: method " + ToString(m) +
                              " needs a skin sample: no face was found and no sample region was given");
      }
      const cv::Rect reg = *sample.region;
      if (reg.empty() || (reg & cv::Rect(0, 0, bgr.cols, bgr.rows)) != reg) {
        throw InvalidArgument("SkinDetector::Detect: sample region " + std::to_string(reg.x) + "," + std::to_string(reg.y) +
                              " " + std::to_string(reg.width) + "x" + std::to_string(reg.height) +
                              " is empty or outside the " + internal::SizeString(bgr.size()) + " image");
      }
      if (int(reg.area()) < params_.grey.min_sample_px) {
        throw InvalidArgument("SkinDetector::Detect: the skin sample has " + std::to_string(reg.area()) +
                              " pixels, fewer than min_sample_px = " + std::to_string(params_.grey.min_sample_px));
      }
      double sum = 0, sum2 = 0, mn = 1e9, mx = -1e9;
      const cv::Mat patch = bgr(reg);
      for (int r = 0; r < patch.rows; ++r) {
        const uint8_t* p = patch.ptr<uint8_t>(r);
        for (int c = 0; c < patch.cols; ++c) {
          const double e = ErrorFeature(m, p[3 * c + 2], p[3 * c + 1], p[3 * c]);
          sum += e;
          sum2 += e * e;
          mn = std::min(mn, e);
          mx = std::max(mx, e);
        }
      }
      const double n = reg.area();
      const double mu = sum / n;
      const double sigma = n > 1 ? std::sqrt(std::max(0.0, (sum2 - n * mu * mu) / (n - 1))) : 0.0;  // normfit
      const double w1 = params_.grey.w1, w2 = params_.grey.w2;
      double lo, hi;
      if (m == SkinMethod::kDistNorm || m == SkinMethod::kDistNormHue) {
        lo = mu - w1 * sigma;
        hi = mu + w2 * sigma;
      } else {
        lo = w1 * mn;
        hi = w2 * mx;
      }
      result.threshold_low = lo;
      result.threshold_high = hi;
      cv::Mat lut(1, 256, CV_8U);
      for (int c = 0; c < 256; ++c) {
        // A code stands for an interval of half a step either side; it is skin when that interval
        // meets [lo, hi], so a zero-width range (a uniform sample) still keeps the sample's colour.
        const double v = CodeValue(m, c), half = 0.5 * CodeStep(m);
        lut.at<uint8_t>(c) = v + half >= lo && v - half <= hi ? 255 : 0;
      }
      // Colour -> feature code -> in range, fused in one pass.
      raw.create(bgr.size(), CV_8UC1);
      const uint8_t* table = impl_->table.data();
      const uint8_t* range = lut.ptr<uint8_t>();
      for (int r = 0; r < bgr.rows; ++r) {
        const uint8_t* p = bgr.ptr<uint8_t>(r);
        uint8_t* o = raw.ptr<uint8_t>(r);
        for (int c = 0; c < bgr.cols; ++c) o[c] = range[table[internal::ColourIndex(p + 3 * c)]];
      }
      break;
    }
    case SkinMethod::kForest: {
      const SkinModel& fm = *impl_->model;
      const int side = std::max(bgr.cols, bgr.rows);
      cv::Mat work = bgr;
      if (side > fm.work_max_side) {
        const double s = double(fm.work_max_side) / side;
        cv::resize(bgr, work, cv::Size(std::max(1, int(std::lround(bgr.cols * s))), std::max(1, int(std::lround(bgr.rows * s)))),
                   0, 0, cv::INTER_AREA);
      }
      cv::Rect region;
      if (sample.region) {
        const double sc = double(work.cols) / bgr.cols;
        region = cv::Rect(int(sample.region->x * sc), int(sample.region->y * sc),
                          std::max(1, int(sample.region->width * sc)), std::max(1, int(sample.region->height * sc)));
      }
      const cv::Mat features = internal::ForestFeatures(work, impl_->log_ratio, fm.bins, region);
      cv::Mat votes;
      fm.forest->predict(features, votes);
      if (fm.context) {
        const cv::Mat context = internal::ContextFeatures(features, votes.reshape(1, work.rows), region);
        fm.context->predict(context, votes);
      }
      cv::Mat prob = votes.reshape(1, work.rows);
      const ForestSkinParams fp = internal::ForestParamsForImage(prob, params_.forest);
      if (fp.grabcut_iterations > 0) prob = RefineByGrabCut(work, prob, fp);
      if (work.size() != bgr.size()) cv::resize(prob, prob, bgr.size(), 0, 0, cv::INTER_LINEAR);
      raw = cv::Mat(bgr.size(), CV_8UC1);
      const float thr = float(fp.threshold);
      for (int r = 0; r < raw.rows; ++r) {
        const float* p = prob.ptr<float>(r);
        uint8_t* o = raw.ptr<uint8_t>(r);
        for (int c = 0; c < raw.cols; ++c) o[c] = p[c] >= thr ? 255 : 0;
      }
      break;
    }
  }
  result.mask = PostProcess(raw, params_.post);
  return result;
}

}  // namespace rgbdhand
