// Trained skin models: the Bayesian RGB histogram (Jones and Rehg) and the random forest over
// colour, neighbourhood and per-image adapted features.

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>

#include "internal/check.h"
#include "internal/rng.h"
#include "rgbdhand/error.h"
#include "rgbdhand/skin.h"
#include "skin/skin_internal.h"

namespace rgbdhand {

namespace internal {

namespace {

int OddKernel(double px) { return std::max(3, 2 * int(std::lround(px / 2)) + 1); }

// Mean and inverse covariance of (cb, cr) over the pixels where `select` is set; false if too few.
struct Cluster {
  double m0 = 0, m1 = 0, i00 = 1, i01 = 0, i11 = 1, mean_y = 0.5;
  double mean_e = 0.06, std_e = 0.05, mean_h = 0.55, std_h = 0.05;
};

// Sets k's (Cb, Cr) mean and inverse covariance from the sums over n pixels, regularised so that a
// very uniform sample does not give an infinitely sharp cluster.
template <class K>
void SetChroma(K& k, double n, double s0, double s1, double s00, double s01, double s11) {
  k.m0 = s0 / n;
  k.m1 = s1 / n;
  const double reg = 1e-4;
  const double c00 = s00 / n - k.m0 * k.m0 + reg, c01 = s01 / n - k.m0 * k.m1, c11 = s11 / n - k.m1 * k.m1 + reg;
  const double det = c00 * c11 - c01 * c01;
  k.i00 = c11 / det;
  k.i01 = -c01 / det;
  k.i11 = c00 / det;
}

// ch: the per-pixel planes (3 Cb, 4 Cr, 5 rotated hue, 7 e, 8 Y).
Cluster FitCluster(const cv::Mat* ch, const cv::Mat& select, Cluster fallback, int min_px) {
  const cv::Mat &cb = ch[3], &cr = ch[4], &y = ch[8], &e = ch[7], &h = ch[5];
  double n = 0, s0 = 0, s1 = 0, s00 = 0, s01 = 0, s11 = 0, sy = 0, se = 0, see = 0, sh = 0, shh = 0;
  for (int r = 0; r < cb.rows; ++r) {
    const float* a = cb.ptr<float>(r);
    const float* b = cr.ptr<float>(r);
    const float* l = y.ptr<float>(r);
    const float* ee = e.ptr<float>(r);
    const float* hh = h.ptr<float>(r);
    const uint8_t* s = select.ptr<uint8_t>(r);
    for (int c = 0; c < cb.cols; ++c) {
      if (!s[c]) continue;
      n += 1;
      s0 += a[c];
      s1 += b[c];
      s00 += double(a[c]) * a[c];
      s01 += double(a[c]) * b[c];
      s11 += double(b[c]) * b[c];
      sy += l[c];
      se += ee[c];
      see += double(ee[c]) * ee[c];
      sh += hh[c];
      shh += double(hh[c]) * hh[c];
    }
  }
  if (n < min_px) return fallback;
  Cluster k;
  SetChroma(k, n, s0, s1, s00, s01, s11);
  k.mean_y = sy / n;
  k.mean_e = se / n;
  k.std_e = std::sqrt(std::max(0.0, see / n - k.mean_e * k.mean_e)) + 0.005;
  k.mean_h = sh / n;
  k.std_h = std::sqrt(std::max(0.0, shh / n - k.mean_h * k.mean_h)) + 0.005;
  return k;
}

}  // namespace

// Feature layout (kForestFeatureCount = 22):
//  0-2 B, G, R / 255; 3 Cb / 255; 4 Cr / 255; 5 rotated hue; 6 S; 7 grey error e; 8 Y / 255;
//  9 histogram log ratio L; 10-12 box means of L over ~1 %, 4 % and 12 % of the longest side;
//  13 local standard deviation of Y (texture); 14 squared Mahalanobis distance in (Cb, Cr) to this
//  image's confident-skin cluster (L > 1); 15 the same to its confident-background cluster (L < -1);
//  16 Y relative to the skin cluster's mean Y; 17 fraction of the image with L > 0;
//  18 box mean (4 %) of exp(-d14 / 2); 19, 20 z-scores of e and of the rotated hue against the
//  skin cluster; 21 1 when the skin cluster comes from a face sample. With a face sample the skin
//  cluster is fitted to the sample's pixels instead of the histogram's confident pixels.
cv::Mat ForestFeatures(const cv::Mat& bgr, const cv::Mat& log_ratio, int bins, const cv::Rect& sample) {
  const int rows = bgr.rows, cols = bgr.cols;
  const int side = std::max(rows, cols);
  cv::Mat ch[9];
  for (cv::Mat& m : ch) m.create(rows, cols, CV_32F);
  cv::Mat L(rows, cols, CV_32F);
  const float* lr = log_ratio.ptr<float>();
  for (int r = 0; r < rows; ++r) {
    const uint8_t* p = bgr.ptr<uint8_t>(r);
    float* o[9];
    for (int k = 0; k < 9; ++k) o[k] = ch[k].ptr<float>(r);
    float* l = L.ptr<float>(r);
    for (int c = 0; c < cols; ++c) {
      const uint8_t b = p[3 * c], g = p[3 * c + 1], rr = p[3 * c + 2];
      const cv::Vec3d ycc = SkinYcbcr(rr, g, b);
      const cv::Vec3d hsv = SkinHsv(rr, g, b);
      o[0][c] = b / 255.f;
      o[1][c] = g / 255.f;
      o[2][c] = rr / 255.f;
      o[3][c] = float(ycc[1] / 255.0);
      o[4][c] = float(ycc[2] / 255.0);
      o[5][c] = float(RotatedHue(hsv[0]));
      o[6][c] = float(hsv[1]);
      o[7][c] = float(GreyError(rr, g, b));
      o[8][c] = float(ycc[0] / 255.0);
      l[c] = lr[(size_t(Bin(b, bins)) * bins + Bin(g, bins)) * bins + Bin(rr, bins)];
    }
  }
  const int k1 = OddKernel(0.01 * side), k2 = OddKernel(0.04 * side), k3 = OddKernel(0.12 * side);
  cv::Mat b1, b2, b3, ymean, ysq, ystd;
  cv::blur(L, b1, cv::Size(k1, k1), cv::Point(-1, -1), cv::BORDER_REFLECT);
  cv::blur(L, b2, cv::Size(k2, k2), cv::Point(-1, -1), cv::BORDER_REFLECT);
  cv::blur(L, b3, cv::Size(k3, k3), cv::Point(-1, -1), cv::BORDER_REFLECT);
  cv::blur(ch[8], ymean, cv::Size(k1, k1), cv::Point(-1, -1), cv::BORDER_REFLECT);
  cv::blur(ch[8].mul(ch[8]), ysq, cv::Size(k1, k1), cv::Point(-1, -1), cv::BORDER_REFLECT);
  cv::sqrt(cv::max(ysq - ymean.mul(ymean), 0.0), ystd);

  // Per-image adaptation: this image's own skin and background colour clusters, seeded by the
  // confident pixels of the trained histogram.
  const cv::Mat skin_sel = L > 1.0f;
  const cv::Mat back_sel = L < -1.0f;
  Cluster prior_skin;  // broad fallback centred on typical skin chroma
  prior_skin.m0 = 110.0 / 255;
  prior_skin.m1 = 155.0 / 255;
  prior_skin.i00 = prior_skin.i11 = 1.0 / (0.04 * 0.04);
  Cluster prior_back = prior_skin;
  prior_back.m0 = prior_back.m1 = 128.0 / 255;
  const cv::Rect face = sample & cv::Rect(0, 0, cols, rows);
  const bool has_face = face.area() >= 4;
  cv::Mat face_sel;
  if (has_face) {
    face_sel = cv::Mat::zeros(rows, cols, CV_8UC1);
    face_sel(face).setTo(255);
  }
  const Cluster ks = has_face ? FitCluster(ch, face_sel, FitCluster(ch, skin_sel, prior_skin, 30), 4)
                              : FitCluster(ch, skin_sel, prior_skin, 30);
  const Cluster kb = FitCluster(ch, back_sel, prior_back, 30);
  const float frac_pos = float(cv::countNonZero(L > 0.0f)) / float(std::max(1, rows * cols));
  cv::Mat ds(rows, cols, CV_32F), db(rows, cols, CV_32F), yrel(rows, cols, CV_32F), sim(rows, cols, CV_32F);
  cv::Mat ze(rows, cols, CV_32F), zh(rows, cols, CV_32F);
  for (int r = 0; r < rows; ++r) {
    const float* a = ch[3].ptr<float>(r);
    const float* b = ch[4].ptr<float>(r);
    const float* y = ch[8].ptr<float>(r);
    float* o1 = ds.ptr<float>(r);
    float* o2 = db.ptr<float>(r);
    float* o3 = yrel.ptr<float>(r);
    float* o4 = sim.ptr<float>(r);
    const float* e = ch[7].ptr<float>(r);
    const float* h = ch[5].ptr<float>(r);
    float* o5 = ze.ptr<float>(r);
    float* o6 = zh.ptr<float>(r);
    for (int c = 0; c < cols; ++c) {
      o5[c] = float((e[c] - ks.mean_e) / ks.std_e);
      o6[c] = float((h[c] - ks.mean_h) / ks.std_h);
      double d0 = a[c] - ks.m0, d1 = b[c] - ks.m1;
      const double d2s = std::min(1e4, ks.i00 * d0 * d0 + 2 * ks.i01 * d0 * d1 + ks.i11 * d1 * d1);
      d0 = a[c] - kb.m0;
      d1 = b[c] - kb.m1;
      const double d2b = std::min(1e4, kb.i00 * d0 * d0 + 2 * kb.i01 * d0 * d1 + kb.i11 * d1 * d1);
      o1[c] = float(d2s);
      o2[c] = float(d2b);
      o3[c] = float(y[c] / std::max(0.02, ks.mean_y));
      o4[c] = float(std::exp(-0.5 * d2s));
    }
  }
  cv::Mat sim_box;
  cv::blur(sim, sim_box, cv::Size(k2, k2), cv::Point(-1, -1), cv::BORDER_REFLECT);

  const cv::Mat planes[kForestFeatureCount] = {ch[0], ch[1], ch[2], ch[3], ch[4], ch[5], ch[6], ch[7], ch[8], L,
                                               b1,    b2,    b3,    ystd,  ds,    db,    yrel,  cv::Mat(rows, cols, CV_32F, cv::Scalar(frac_pos)),
                                               sim_box, ze, zh, cv::Mat(rows, cols, CV_32F, cv::Scalar(has_face ? 1.f : 0.f))};
  cv::Mat out(rows * cols, kForestFeatureCount, CV_32F);
  for (int r = 0; r < rows; ++r) {
    const float* src[kForestFeatureCount];
    for (int f = 0; f < kForestFeatureCount; ++f) src[f] = planes[f].ptr<float>(r);
    for (int c = 0; c < cols; ++c) {
      float* o = out.ptr<float>(r * cols + c);
      for (int f = 0; f < kForestFeatureCount; ++f) o[f] = src[f][c];
    }
  }
  return out;
}

namespace {

// Mean and inverse covariance of (Cb, Cr) (feature columns 3 and 4) over the rows where keep(p) holds.
struct Chroma {
  double m0 = 110.0 / 255, m1 = 155.0 / 255, i00 = 1.0 / (0.04 * 0.04), i01 = 0, i11 = 1.0 / (0.04 * 0.04);
  double D2(double cb, double cr) const {
    const double d0 = cb - m0, d1 = cr - m1;
    return std::min(1e4, i00 * d0 * d0 + 2 * i01 * d0 * d1 + i11 * d1 * d1);
  }
};

template <class Keep>
Chroma FitChroma(const cv::Mat& features, const float* prob, Keep keep, Chroma fallback) {
  double n = 0, s0 = 0, s1 = 0, s00 = 0, s01 = 0, s11 = 0;
  for (int i = 0; i < features.rows; ++i) {
    if (!keep(prob[i])) continue;
    const float* f = features.ptr<float>(i);
    n += 1;
    s0 += f[3];
    s1 += f[4];
    s00 += double(f[3]) * f[3];
    s01 += double(f[3]) * f[4];
    s11 += double(f[4]) * f[4];
  }
  if (n < 30) return fallback;
  Chroma k;
  SetChroma(k, n, s0, s1, s00, s01, s11);
  return k;
}

}  // namespace

// Layout after the kForestFeatureCount first-stage features (kContextOnlyCount = 14):
//  0 P; 1-3 box means of P over ~1 %, 4 % and 12 % of the longest side; 4 standard deviation of P
//  over 4 %; 5-8 the 1 % box mean of P 6 % of the side to the left, right, above and below (clamped
//  at the border); 9 the maximum of P over 4 %; 10, 11 squared Mahalanobis distances in (Cb, Cr) to
//  this image's pixels with P >= 0.8 and with P < 0.2 (broad priors when fewer than 30); 12 the mean
//  P over the face sample (else over P >= 0.5), 13 P minus it.
// All cues are local or relative to this image's own skin. Cues of how much of the image is skin
// (its mean P, its skin fraction, the area of the pixel's skin component, the adaptive threshold of
// `ycbcr`'s rule on P) were tried and dropped: they learn the training sets' framing, and a model
// trained on wide views then rejects close-ups (docs/skin.md).
cv::Mat ContextFeatures(const cv::Mat& features, const cv::Mat& prob, const cv::Rect& sample) {
  CV_Assert(prob.type() == CV_32FC1 && prob.isContinuous() && features.type() == CV_32FC1 &&
            features.rows == prob.rows * prob.cols && features.cols == kForestFeatureCount);
  const int rows = prob.rows, cols = prob.cols, side = std::max(rows, cols);
  const int k1 = OddKernel(0.01 * side), k2 = OddKernel(0.04 * side), k3 = OddKernel(0.12 * side);
  const int d = std::max(1, int(std::lround(0.06 * side)));
  cv::Mat b1, b2, b3, sq, spread, peak;
  cv::blur(prob, b1, cv::Size(k1, k1), cv::Point(-1, -1), cv::BORDER_REFLECT);
  cv::blur(prob, b2, cv::Size(k2, k2), cv::Point(-1, -1), cv::BORDER_REFLECT);
  cv::blur(prob, b3, cv::Size(k3, k3), cv::Point(-1, -1), cv::BORDER_REFLECT);
  cv::blur(prob.mul(prob), sq, cv::Size(k2, k2), cv::Point(-1, -1), cv::BORDER_REFLECT);
  cv::sqrt(cv::max(sq - b2.mul(b2), 0.0), spread);
  cv::dilate(prob, peak, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k2, k2)));
  const cv::Mat skin = prob >= 0.5f;
  const float* p = prob.ptr<float>();
  Chroma back_prior;
  back_prior.m0 = back_prior.m1 = 128.0 / 255;
  const Chroma ks = FitChroma(features, p, [](float v) { return v >= 0.8f; }, Chroma{});
  const Chroma kb = FitChroma(features, p, [](float v) { return v < 0.2f; }, back_prior);
  // P at the face sample (else over the pixels with P >= 0.5): what skin scores in this image.
  const cv::Rect face = sample & cv::Rect(0, 0, cols, rows);
  const bool has_face = face.area() >= 4;
  float ref = 0.5f;
  if (has_face) {
    ref = float(cv::mean(prob(face))[0]);
  } else if (cv::countNonZero(skin) > 0) {
    ref = float(cv::mean(prob, skin)[0]);
  }

  cv::Mat out(rows * cols, kContextFeatureCount, CV_32F);
  for (int r = 0; r < rows; ++r) {
    const int up = std::max(0, r - d), down = std::min(rows - 1, r + d);
    const float* bb1 = b1.ptr<float>(r);
    const float* bu = b1.ptr<float>(up);
    const float* bd = b1.ptr<float>(down);
    const float* bb2 = b2.ptr<float>(r);
    const float* bb3 = b3.ptr<float>(r);
    const float* sp = spread.ptr<float>(r);
    const float* pk = peak.ptr<float>(r);
    for (int c = 0; c < cols; ++c) {
      const int i = r * cols + c;
      const float* f = features.ptr<float>(i);
      float* o = out.ptr<float>(i);
      std::copy(f, f + kForestFeatureCount, o);
      float* x = o + kForestFeatureCount;
      x[0] = p[i];
      x[1] = bb1[c];
      x[2] = bb2[c];
      x[3] = bb3[c];
      x[4] = sp[c];
      x[5] = bb1[std::max(0, c - d)];
      x[6] = bb1[std::min(cols - 1, c + d)];
      x[7] = bu[c];
      x[8] = bd[c];
      x[9] = pk[c];
      x[10] = float(ks.D2(f[3], f[4]));
      x[11] = float(kb.D2(f[3], f[4]));
      x[12] = ref;
      x[13] = p[i] - ref;
    }
  }
  return out;
}

}  // namespace internal

namespace {

cv::Mat ResizeTo(const cv::Mat& m, int max_side, int interpolation) {
  const int side = std::max(m.cols, m.rows);
  if (side <= max_side) return m;
  const double s = double(max_side) / side;
  cv::Mat out;
  cv::resize(m, out, cv::Size(std::max(1, int(std::lround(m.cols * s))), std::max(1, int(std::lround(m.rows * s)))), 0, 0,
             interpolation);
  return out;
}

}  // namespace

SkinModel TrainSkinModel(const std::vector<std::vector<SkinTrainingImage>>& sets, const SkinTrainParams& params,
                         const SkinProgress& progress) {
  ThrowIfInvalid(params.Validate(), "TrainSkinModel");
  if (sets.empty()) throw InvalidArgument("TrainSkinModel: no training sets");
  int64_t total_images = 0;
  for (size_t s = 0; s < sets.size(); ++s) {
    if (sets[s].empty()) throw InvalidArgument("TrainSkinModel: training set " + std::to_string(s + 1) + " is empty");
    for (const SkinTrainingImage& im : sets[s]) {
      internal::RequireType(im.bgr, CV_8UC3, "TrainSkinModel", "image");
      internal::RequireType(im.mask, CV_8UC1, "TrainSkinModel", "mask");
      internal::RequireSize(im.mask, im.bgr.size(), "TrainSkinModel", "mask", "its image");
    }
    total_images += int64_t(sets[s].size());
  }
  const bool forest = params.method == SkinMethod::kForest;
  if (forest && params.context && total_images < params.context_folds) {
    throw InvalidArgument("TrainSkinModel: the context stage needs at least " + std::to_string(params.context_folds) +
                          " training images (one per fold), got " + std::to_string(total_images) +
                          "; train a single stage instead (SkinTrainParams::context = false, CLI --no-context)");
  }
  const int64_t work_total = total_images * (forest ? (params.context ? 3 : 2) : 1);
  int64_t done = 0;

  // Pass 1: the histogram, normalised per set, then averaged over the sets.
  const int bins = params.bins;
  const int n = bins * bins * bins;
  SkinModel model;
  model.method = params.method;
  model.bins = bins;
  model.work_max_side = params.work_max_side;
  model.skin_prob = cv::Mat::zeros(n, 1, CV_32F);
  model.nonskin_prob = cv::Mat::zeros(n, 1, CV_32F);
  std::vector<double> skin_acc(n, 0.0), non_acc(n, 0.0);
  double prior_skin = 0;
  for (const auto& set : sets) {
    std::vector<double> s_counts(n, 0.0), ns_counts(n, 0.0);
    double s_total = 0, ns_total = 0;
    for (const SkinTrainingImage& im : set) {
      for (int r = 0; r < im.bgr.rows; ++r) {
        const uint8_t* p = im.bgr.ptr<uint8_t>(r);
        const uint8_t* m = im.mask.ptr<uint8_t>(r);
        for (int c = 0; c < im.bgr.cols; ++c) {
          const int i = (internal::Bin(p[3 * c], bins) * bins + internal::Bin(p[3 * c + 1], bins)) * bins +
                        internal::Bin(p[3 * c + 2], bins);
          if (m[c] > 127) {
            s_counts[i] += 1;
            s_total += 1;
          } else {
            ns_counts[i] += 1;
            ns_total += 1;
          }
        }
      }
      if (progress) progress(++done, work_total);
    }
    if (s_total == 0 || ns_total == 0) throw InvalidArgument("TrainSkinModel: a training set has no skin or no non-skin pixel");
    for (int i = 0; i < n; ++i) {
      skin_acc[i] += s_counts[i] / s_total / double(sets.size());
      non_acc[i] += ns_counts[i] / ns_total / double(sets.size());
    }
    prior_skin += s_total / (s_total + ns_total) / double(sets.size());
  }
  for (int i = 0; i < n; ++i) {
    model.skin_prob.at<float>(i) = float(skin_acc[i]);
    model.nonskin_prob.at<float>(i) = float(non_acc[i]);
  }
  // theta: the ratio with the best F1 on the (set-balanced) training pixels. Bins sorted by ratio;
  // taking bins in that order traces every achievable operating point.
  {
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    auto ratio = [&](int i) { return non_acc[i] > 0 ? skin_acc[i] / non_acc[i] : (skin_acc[i] > 0 ? 1e30 : 0.0); };
    std::sort(order.begin(), order.end(), [&](int a, int b) { return ratio(a) > ratio(b); });
    double tp = 0, fp = 0, best_f1 = -1, best_theta = 1.0;
    for (int k = 0; k < n; ++k) {
      const int i = order[k];
      if (skin_acc[i] <= 0) break;
      tp += prior_skin * skin_acc[i];
      fp += (1 - prior_skin) * non_acc[i];
      const double fn = prior_skin - tp;
      const double f1 = 2 * tp / (2 * tp + fp + fn);
      const bool boundary = k + 1 == n || ratio(order[k + 1]) < ratio(i);
      if (boundary && f1 > best_f1) {
        best_f1 = f1;
        best_theta = std::min(1e6, ratio(i));
      }
    }
    model.theta = best_theta;
  }
  if (!forest) return model;

  // Pass 2: forest features on sampled pixels, the same number from each set.
  const cv::Mat log_ratio = internal::HistogramLogRatio(model);
  std::mt19937_64 rng(params.seed);
  const int folds = params.context ? params.context_folds : 0;
  struct Picked {
    const SkinTrainingImage* image;
    std::vector<int> rows;  // sampled pixels (row-major index at the working size)
    int fold;
  };
  std::vector<Picked> picked;
  cv::Mat samples;
  std::vector<float> labels;
  std::vector<int> sample_fold;
  struct Work {
    cv::Mat features;
    cv::Size size;
    cv::Rect sample;  // the face sample at the working size, or empty
  };
  auto features_of = [&](const SkinTrainingImage& im, cv::Mat* small_mask) {
    const cv::Mat small = ResizeTo(im.bgr, params.work_max_side, cv::INTER_AREA);
    if (small_mask) *small_mask = ResizeTo(im.mask, params.work_max_side, cv::INTER_AREA);
    cv::Rect region;
    if (im.sample) {
      const double sc = double(small.cols) / im.bgr.cols;
      region = cv::Rect(int(im.sample->x * sc), int(im.sample->y * sc), std::max(1, int(im.sample->width * sc)),
                        std::max(1, int(im.sample->height * sc)));
    }
    return Work{internal::ForestFeatures(small, log_ratio, bins, region), small.size(), region};
  };
  for (const auto& set : sets) {
    const int per_image = std::max(1, params.samples_per_set / int(set.size()));
    // Images are dealt to the folds in a seeded random order, so each fold holds part of every set.
    // The count runs on across sets, so that no fold is empty when there are at least `folds` images.
    std::vector<int> fold_of(set.size());
    for (size_t i = 0; i < set.size(); ++i) fold_of[i] = folds > 0 ? int((picked.size() + i) % size_t(folds)) : 0;
    if (folds > 0) std::shuffle(fold_of.begin(), fold_of.end(), rng);  // (a single stage samples as it always did)
    for (size_t ii = 0; ii < set.size(); ++ii) {
      const SkinTrainingImage& im = set[ii];
      cv::Mat small_mask;
      const auto [f, size, region] = features_of(im, &small_mask);
      Picked pk{&im, {}, fold_of[ii]};
      std::uniform_int_distribution<int> pick(0, f.rows - 1);
      for (int k = 0; k < per_image; ++k) {
        const int i = pick(rng);
        pk.rows.push_back(i);
        samples.push_back(f.row(i));
        labels.push_back(small_mask.at<uint8_t>(i / size.width, i % size.width) > 127 ? 1.f : 0.f);
        sample_fold.push_back(pk.fold);
      }
      picked.push_back(std::move(pk));
      if (progress) progress(++done, work_total);
    }
  }
  // The forests draw from the thread's cv::theRNG(): start it from the seed, so a model does not
  // depend on what the thread did before.
  const internal::ScopedTheRng rng_scope(params.seed);
  auto train_forest = [&params](const cv::Mat& x, const std::vector<float>& y) {
    cv::Ptr<cv::ml::RTrees> rf = cv::ml::RTrees::create();
    rf->setMaxDepth(params.max_depth);
    rf->setMinSampleCount(params.min_sample_count);
    rf->setRegressionAccuracy(0.0f);
    rf->setUseSurrogates(false);
    rf->setMaxCategories(2);
    rf->setPriors(cv::Mat());
    rf->setCalculateVarImportance(false);
    rf->setActiveVarCount(0);
    rf->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER, params.trees, 0.0));
    rf->train(cv::ml::TrainData::create(x, cv::ml::ROW_SAMPLE, cv::Mat(y, true)));
    return rf;
  };
  model.forest = train_forest(samples, labels);
  if (folds == 0) return model;

  // Auto-context (Tu and Bai, 2010): a second forest sees the first stage's probabilities around each
  // pixel. Its training probabilities come from first-stage forests that did not see the image (one
  // per fold), so that they are as wrong as they will be on new images.
  std::vector<cv::Ptr<cv::ml::RTrees>> fold_forest(static_cast<size_t>(folds));
  for (int k = 0; k < folds; ++k) {
    cv::Mat x;
    std::vector<float> y;
    for (int i = 0; i < samples.rows; ++i) {
      if (sample_fold[size_t(i)] == k) continue;
      x.push_back(samples.row(i));
      y.push_back(labels[size_t(i)]);
    }
    fold_forest[size_t(k)] = train_forest(x, y);
  }
  cv::Mat context_samples(samples.rows, internal::kContextFeatureCount, CV_32F);
  int next = 0;
  for (const Picked& pk : picked) {
    const auto [f, size, region] = features_of(*pk.image, nullptr);
    cv::Mat votes;
    fold_forest[size_t(pk.fold)]->predict(f, votes);
    const cv::Mat ctx = internal::ContextFeatures(f, votes.reshape(1, size.height), region);
    for (const int i : pk.rows) ctx.row(i).copyTo(context_samples.row(next++));
    if (progress) progress(++done, work_total);
  }
  model.context = train_forest(context_samples, labels);
  return model;
}

}  // namespace rgbdhand
