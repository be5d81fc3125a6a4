// Gesture features and the three classifiers: FEMD templates, pruned moment tree, HOG + curve SVM.

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "rgbdhand/error.h"
#include "rgbdhand/gesture_classifier.h"

namespace rgbdhand {
namespace {

constexpr int kCurveSummaryBins = 36;

// The square crop around the mask's bounding box (10 % margin), as a transform from bbox-local
// pixels to the crop.
cv::Matx23d CropTransform(const cv::Mat& mask, int side) {
  const cv::Rect box = cv::boundingRect(mask);
  const double extent = std::max(1, std::max(box.width, box.height)) * 1.1;
  const double s = side / extent;
  const double cx = box.x + 0.5 * (box.width - 1), cy = box.y + 0.5 * (box.height - 1);
  return {s, 0, 0.5 * (side - 1) - s * cx, 0, s, 0.5 * (side - 1) - s * cy};
}

// HOG (Dalal and Triggs): 8 px cells, 2x2-cell blocks, stride one cell, 9 unsigned orientation bins
// with linear orientation interpolation, L2-Hys block normalisation. Input CV_32F.
void AppendHog(const cv::Mat& img, std::vector<float>& out) {
  constexpr int kCell = 8, kBins = 9;
  cv::Mat gx, gy;
  cv::Sobel(img, gx, CV_32F, 1, 0, 1);
  cv::Sobel(img, gy, CV_32F, 0, 1, 1);
  const int cells_r = img.rows / kCell, cells_c = img.cols / kCell;
  std::vector<float> hist(static_cast<size_t>(cells_r * cells_c * kBins), 0.f);
  for (int r = 0; r < cells_r * kCell; ++r) {
    const float* px = gx.ptr<float>(r);
    const float* py = gy.ptr<float>(r);
    for (int c = 0; c < cells_c * kCell; ++c) {
      const float mag = std::sqrt(px[c] * px[c] + py[c] * py[c]);
      if (mag <= 0) continue;
      float ang = std::atan2(py[c], px[c]);
      if (ang < 0) ang += float(CV_PI);
      const float pos = ang / float(CV_PI) * kBins - 0.5f;
      int b0 = static_cast<int>(std::floor(pos));
      const float w1 = pos - b0;
      const int b1 = (b0 + 1 + kBins) % kBins;
      b0 = (b0 + kBins) % kBins;
      float* h = &hist[static_cast<size_t>(((r / kCell) * cells_c + c / kCell) * kBins)];
      h[b0] += mag * (1 - w1);
      h[b1] += mag * w1;
    }
  }
  for (int br = 0; br + 1 < cells_r; ++br) {
    for (int bc = 0; bc + 1 < cells_c; ++bc) {
      float block[4 * kBins];
      int k = 0;
      for (int dr = 0; dr < 2; ++dr)
        for (int dc = 0; dc < 2; ++dc)
          for (int b = 0; b < kBins; ++b) block[k++] = hist[static_cast<size_t>(((br + dr) * cells_c + bc + dc) * kBins + b)];
      for (int pass = 0; pass < 2; ++pass) {
        double norm = 1e-6;
        for (float v : block) norm += double(v) * v;
        norm = std::sqrt(norm);
        for (float& v : block) v = std::min(float(v / norm), pass == 0 ? 0.2f : 1.f);
      }
      out.insert(out.end(), block, block + 4 * kBins);
    }
  }
}

size_t HogSize(int side) { return static_cast<size_t>((side / 8 - 1) * (side / 8 - 1) * 36); }

size_t AppearanceSize(const SvmParams& p) {
  return 2 * HogSize(p.crop_px) + static_cast<size_t>(p.thumb_px * p.thumb_px) + kCurveSummaryBins;
}

// The appearance vector: HOG of the silhouette crop, HOG of the depth crop (when depth exists and
// the params ask), and the curve at 10-degree resolution (max per 10 bins; 0 without a curve).
std::vector<float> Appearance(const GestureInput& in, const CenterDistanceCurve& curve, const SvmParams& p) {
  std::vector<float> out;
  const HandObservation& h = in.hand;
  const int side = p.crop_px;
  if (h.mask.empty() || cv::countNonZero(h.mask) == 0) {
    out.assign(AppearanceSize(p), 0.f);  // an empty hand: zeros of the right length
    return out;
  }
  cv::Matx23d t = CropTransform(h.mask, side);
  if (p.align_axis && h.palm_radius_px > 0) {
    // Rotate about the palm centre so the hand axis (wrist -> fingers) points up, then take the
    // bounding box of the rotated mask.
    const cv::Point2d c = h.palm_center_px - cv::Point2d(h.bbox_px.x, h.bbox_px.y);
    const double angle = std::atan2(-h.axis_dir.y, h.axis_dir.x) * 180.0 / CV_PI - 90.0;
    const int diag = static_cast<int>(std::ceil(std::hypot(h.mask.cols, h.mask.rows))) + 2;
    cv::Mat rot = cv::getRotationMatrix2D(c, -angle, 1.0);
    rot.at<double>(0, 2) += 0.5 * diag - c.x;
    rot.at<double>(1, 2) += 0.5 * diag - c.y;
    cv::Mat rotated;
    cv::warpAffine(h.mask, rotated, rot, cv::Size(diag, diag), cv::INTER_NEAREST);
    if (cv::countNonZero(rotated) > 0) {
      const cv::Matx23d t2 = CropTransform(rotated, side);
      const cv::Matx33d a(t2(0, 0), t2(0, 1), t2(0, 2), t2(1, 0), t2(1, 1), t2(1, 2), 0, 0, 1);
      const cv::Matx33d b(rot.at<double>(0, 0), rot.at<double>(0, 1), rot.at<double>(0, 2), rot.at<double>(1, 0),
                          rot.at<double>(1, 1), rot.at<double>(1, 2), 0, 0, 1);
      const cv::Matx33d ab = a * b;
      t = cv::Matx23d(ab(0, 0), ab(0, 1), ab(0, 2), ab(1, 0), ab(1, 1), ab(1, 2));
    }
  }
  if (p.palm_crop_radii > 0 && h.palm_radius_px > 0) {
    // Palm-centred: a square of palm_crop_radii palm radii, its centre shifted along the hand axis
    // towards the fingers, in bbox-local pixels; steady whatever length of forearm is left.
    const double extent = p.palm_crop_radii * h.palm_radius_px;
    const double sc = side / extent;
    const cv::Point2d c = h.palm_center_px - cv::Point2d(h.bbox_px.x, h.bbox_px.y) +
                          p.palm_crop_shift_radii * h.palm_radius_px * h.axis_dir;
    t = cv::Matx23d(sc, 0, 0.5 * (side - 1) - sc * c.x, 0, sc, 0.5 * (side - 1) - sc * c.y);
  }
  cv::Mat mask_f, crop;
  h.mask.convertTo(mask_f, CV_32F, 1.0 / 255.0);
  cv::warpAffine(mask_f, crop, t, cv::Size(side, side), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
  AppendHog(crop, out);
  // Depth channel: normalised depth inside the hand (0.5 = median, near = bright); outside (and at
  // invalid readings) 0, or with depth_relief the median level, so its HOG sees the hand's inner
  // relief rather than its outline again (the silhouette channel has the outline).
  cv::Mat depth_crop = cv::Mat::zeros(side, side, CV_32F);
  const bool has_depth = p.depth_channel && !in.depth.depth.empty() && in.depth.depth.type() == CV_16UC1;
  if (has_depth) {
    const cv::Rect box = h.bbox_px & cv::Rect(0, 0, in.depth.depth.cols, in.depth.depth.rows);
    const float bg = p.depth_relief ? 0.5f : 0.f;
    cv::Mat local(h.mask.size(), CV_32F, cv::Scalar(bg));
    std::vector<float> vals;
    for (int r = 0; r < box.height; ++r) {
      for (int c = 0; c < box.width; ++c) {
        const int mr = box.y + r - h.bbox_px.y, mc = box.x + c - h.bbox_px.x;
        if (!h.mask.at<uint8_t>(mr, mc)) continue;
        const uint16_t v = in.depth.depth.at<uint16_t>(box.y + r, box.x + c);
        if (v) vals.push_back(float(v));
      }
    }
    if (!vals.empty()) {
      std::nth_element(vals.begin(), vals.begin() + vals.size() / 2, vals.end());
      const double median = vals[vals.size() / 2];
      const double range = in.depth.depth_unit_m > 0 ? p.depth_range_m / in.depth.depth_unit_m : p.depth_range_units;
      for (int r = 0; r < box.height; ++r) {
        for (int c = 0; c < box.width; ++c) {
          const int mr = box.y + r - h.bbox_px.y, mc = box.x + c - h.bbox_px.x;
          const uint16_t v = in.depth.depth.at<uint16_t>(box.y + r, box.x + c);
          if (!h.mask.at<uint8_t>(mr, mc) || !v) continue;
          local.at<float>(mr, mc) = float(std::clamp(0.5 - 0.5 * (v - median) / range, 0.02, 1.0));  // near = bright
        }
      }
      cv::warpAffine(local, depth_crop, t, cv::Size(side, side), cv::INTER_LINEAR, cv::BORDER_CONSTANT, bg);
    }
  }
  AppendHog(depth_crop, out);
  cv::Mat thumb;
  cv::resize(has_depth ? depth_crop : crop, thumb, cv::Size(p.thumb_px, p.thumb_px), 0, 0, cv::INTER_AREA);
  for (int r = 0; r < thumb.rows; ++r) out.insert(out.end(), thumb.ptr<float>(r), thumb.ptr<float>(r) + thumb.cols);
  const int n = static_cast<int>(curve.distance.size());
  for (int b = 0; b < kCurveSummaryBins; ++b) {
    double m = 0;
    for (int i = b * n / kCurveSummaryBins; i < (b + 1) * n / kCurveSummaryBins; ++i) m = std::max(m, curve.distance[i]);
    out.push_back(float(m / 4.0));
  }
  return out;
}

int LabelIndex(const std::vector<std::string>& labels, const std::string& l) {
  return static_cast<int>(std::lower_bound(labels.begin(), labels.end(), l) - labels.begin());
}

std::string SvmToString(const cv::Ptr<cv::ml::SVM>& svm) {
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "opencv_ml_svm" << "{";
  svm->write(fs);
  fs << "}";
  return fs.releaseAndGetString();
}

cv::Ptr<cv::ml::SVM> SvmFromString(const std::string& text) {
  cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
  cv::Ptr<cv::ml::SVM> svm = cv::ml::SVM::create();
  svm->read(fs["opencv_ml_svm"]);
  if (!svm->isTrained()) throw InvalidArgument("GestureClassifier: the model's SVM is not trained or unreadable");
  return svm;
}

cv::Mat Standardise(const std::vector<float>& v, const GestureModel& m) {
  cv::Mat row(1, static_cast<int>(v.size()), CV_32F);
  for (size_t i = 0; i < v.size(); ++i) row.at<float>(0, static_cast<int>(i)) = (v[i] - m.feature_mean[i]) * m.feature_scale[i];
  return row;
}

}  // namespace

std::string ToString(GestureClassifierKind kind) {
  switch (kind) {
    case GestureClassifierKind::kFemd: return "femd";
    case GestureClassifierKind::kTree: return "tree";
    case GestureClassifierKind::kSvm: return "svm";
  }
  return "?";
}

std::optional<GestureClassifierKind> GestureClassifierKindFromString(std::string_view name) {
  for (GestureClassifierKind k : {GestureClassifierKind::kFemd, GestureClassifierKind::kTree, GestureClassifierKind::kSvm}) {
    if (name == ToString(k)) return k;
  }
  return std::nullopt;
}

std::vector<std::string> GestureClassifierNames() { return {"femd", "tree", "svm"}; }

std::vector<std::string> GestureClassifierParams::Validate() const {
  std::vector<std::string> p;
  for (const auto& list : {curve.Validate(), fingers.Validate(), femd.Validate(), moments.Validate()}) {
    p.insert(p.end(), list.begin(), list.end());
  }
  if (tree.max_depth < 1 || tree.max_depth > 30) p.push_back("tree.max_depth must be in [1, 30]");
  if (tree.min_samples_split < 2) p.push_back("tree.min_samples_split must be >= 2");
  if (tree.cv_folds < 2 || tree.cv_folds > 20) p.push_back("tree.cv_folds must be in [2, 20]");
  if (svm.crop_px < 32 || svm.crop_px > 128 || svm.crop_px % 8) p.push_back("svm.crop_px must be a multiple of 8 in [32, 128]");
  if (!(svm.c > 0)) p.push_back("svm.c must be > 0");
  if (!(svm.gamma >= 0)) p.push_back("svm.gamma must be >= 0");
  if (!(svm.depth_range_m > 0) || !(svm.depth_range_units > 0)) p.push_back("svm depth ranges must be > 0");
  if (!(svm.curve_weight >= 0) || !(svm.hog_weight >= 0) || !(svm.thumb_weight >= 0)) p.push_back("svm block weights must be >= 0");
  if (svm.thumb_px < 4 || svm.thumb_px > 64) p.push_back("svm.thumb_px must be in [4, 64]");
  if (femd_templates_per_class < 1 || femd_templates_per_class > 1000) p.push_back("femd_templates_per_class must be in [1, 1000]");
  return p;
}

GestureFeatures ComputeGestureFeatures(const GestureInput& input, const GestureClassifierParams& params) {
  GestureFeatures f;
  f.curve = ComputeCenterDistanceCurve(input.hand, params.curve);
  f.fingers = FindFingers(f.curve, params.fingers);
  f.signature = MakeFemdSignature(f.curve, f.fingers);
  if (params.kind == GestureClassifierKind::kTree) {
    f.moments = CentralMoments3d(HandPoints(input.hand, input.depth, params.moments));
  }
  if (params.kind == GestureClassifierKind::kSvm) f.appearance = Appearance(input, f.curve, params.svm);
  return f;
}

GestureModel TrainGestureClassifier(const std::vector<GestureFeatures>& features,
                                    const std::vector<std::string>& labels, const GestureClassifierParams& params) {
  ThrowIfInvalid(params.Validate(), "TrainGestureClassifier");
  if (features.size() != labels.size() || features.empty()) {
    throw InvalidArgument("TrainGestureClassifier: features and labels must be non-empty and of one length (got " +
                          std::to_string(features.size()) + " and " + std::to_string(labels.size()) + ")");
  }
  GestureModel m;
  m.params = params;
  m.labels = labels;
  std::sort(m.labels.begin(), m.labels.end());
  m.labels.erase(std::unique(m.labels.begin(), m.labels.end()), m.labels.end());
  if (m.labels.size() < 2) throw InvalidArgument("TrainGestureClassifier: need at least two distinct labels");
  std::vector<int> y(labels.size());
  for (size_t i = 0; i < labels.size(); ++i) y[i] = LabelIndex(m.labels, labels[i]);
  const int classes = static_cast<int>(m.labels.size());
  switch (params.kind) {
    case GestureClassifierKind::kFemd: {
      for (int c = 0; c < classes; ++c) {
        std::vector<int> idx;
        for (size_t i = 0; i < y.size(); ++i) {
          if (y[i] == c) idx.push_back(static_cast<int>(i));
        }
        const int keep = std::min<int>(params.femd_templates_per_class, static_cast<int>(idx.size()));
        for (int k = 0; k < keep; ++k) {
          const int i = idx[static_cast<size_t>(k) * idx.size() / keep];
          m.templates.push_back({c, features[i].signature});
        }
      }
      break;
    }
    case GestureClassifierKind::kTree: {
      std::vector<std::vector<double>> x;
      for (const GestureFeatures& f : features) {
        if (f.moments.size() != kMomentFeatureCount) throw InvalidArgument("TrainGestureClassifier: tree needs moments");
        x.push_back(f.moments);
      }
      const PrunedTree t = TrainPrunedTree(x, y, classes, params.tree, params.seed);
      m.tree = t.nodes;
      m.tree_alpha = t.alpha;
      break;
    }
    case GestureClassifierKind::kSvm: {
      const size_t dims = features[0].appearance.size();
      if (dims == 0) throw InvalidArgument("TrainGestureClassifier: svm needs appearance features");
      cv::Mat x(static_cast<int>(features.size()), static_cast<int>(dims), CV_32F);
      for (size_t i = 0; i < features.size(); ++i) {
        if (features[i].appearance.size() != dims) throw InvalidArgument("TrainGestureClassifier: appearance sizes differ");
        std::copy(features[i].appearance.begin(), features[i].appearance.end(), x.ptr<float>(static_cast<int>(i)));
      }
      // Centre each dimension; scale each block (HOG silhouette, HOG depth, thumbnail, curve) by one
      // factor so its total variance equals its weight. Per-dimension scaling would blow up
      // near-constant HOG bins.
      m.feature_mean.assign(dims, 0.f);
      m.feature_scale.assign(dims, 1.f);
      cv::Mat mean;
      cv::reduce(x, mean, 0, cv::REDUCE_AVG);
      for (size_t d = 0; d < dims; ++d) m.feature_mean[d] = mean.at<float>(0, static_cast<int>(d));
      if (dims != AppearanceSize(params.svm)) throw InvalidArgument("TrainGestureClassifier: appearance size does not match the svm params");
      const size_t hog = HogSize(params.svm.crop_px);
      const size_t bounds[5] = {0, hog, 2 * hog, 2 * hog + static_cast<size_t>(params.svm.thumb_px * params.svm.thumb_px), dims};
      const double weights[4] = {params.svm.hog_weight, params.svm.hog_weight, params.svm.thumb_weight, params.svm.curve_weight};
      double weight_sum = 0;
      for (int b = 0; b < 4; ++b) {
        double var = 0;
        for (size_t d = bounds[b]; d < bounds[b + 1]; ++d) {
          for (int i = 0; i < x.rows; ++i) {
            const double v = x.at<float>(i, static_cast<int>(d)) - m.feature_mean[d];
            var += v * v;
          }
        }
        var /= double(x.rows);  // total variance of the block
        const float s = var > 1e-12 ? float(std::sqrt(weights[b] / var)) : 0.f;
        if (s > 0) weight_sum += weights[b];
        for (size_t d = bounds[b]; d < bounds[b + 1]; ++d) m.feature_scale[d] = s;
      }
      cv::Mat xs(x.size(), CV_32F);
      for (int i = 0; i < x.rows; ++i) {
        for (size_t d = 0; d < dims; ++d) {
          xs.at<float>(i, static_cast<int>(d)) = (x.at<float>(i, static_cast<int>(d)) - m.feature_mean[d]) * m.feature_scale[d];
        }
      }
      cv::Ptr<cv::ml::SVM> svm = cv::ml::SVM::create();
      svm->setType(cv::ml::SVM::C_SVC);
      svm->setKernel(cv::ml::SVM::RBF);
      svm->setC(params.svm.c);
      svm->setGamma(params.svm.gamma > 0 ? params.svm.gamma : 1.0 / std::max(1e-9, weight_sum));
      svm->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER + cv::TermCriteria::EPS, 10000, 1e-6));
      cv::Mat yl(static_cast<int>(y.size()), 1, CV_32S);
      for (size_t i = 0; i < y.size(); ++i) yl.at<int>(static_cast<int>(i)) = y[i];
      svm->train(xs, cv::ml::ROW_SAMPLE, yl);
      m.svm_yaml = SvmToString(svm);
      break;
    }
  }
  return m;
}

GestureClassifier::GestureClassifier(GestureModel model) : model_(std::move(model)) {
  if (model_.labels.empty()) throw InvalidArgument("GestureClassifier: the model has no labels");
  if (model_.params.kind == GestureClassifierKind::kSvm) svm_ = SvmFromString(model_.svm_yaml);
  if (model_.params.kind == GestureClassifierKind::kTree && model_.tree.empty()) {
    throw InvalidArgument("GestureClassifier: the tree model has no nodes");
  }
  if (model_.params.kind == GestureClassifierKind::kFemd && model_.templates.empty()) {
    throw InvalidArgument("GestureClassifier: the femd model has no templates");
  }
}

GesturePrediction GestureClassifier::Predict(const GestureInput& input) const {
  return Predict(ComputeGestureFeatures(input, model_.params));
}

GesturePrediction GestureClassifier::Predict(const GestureFeatures& f) const {
  GesturePrediction p;
  const int classes = static_cast<int>(model_.labels.size());
  switch (model_.params.kind) {
    case GestureClassifierKind::kFemd: {
      // Nearest template; confidence from the nearest template of another class.
      std::vector<double> best(classes, 1e300);
      for (const GestureTemplate& t : model_.templates) {
        best[t.label] = std::min(best[t.label], Femd(f.signature, t.signature, model_.params.femd));
      }
      p.label_index = static_cast<int>(std::min_element(best.begin(), best.end()) - best.begin());
      double second = 1e300;
      for (int c = 0; c < classes; ++c) {
        if (c != p.label_index) second = std::min(second, best[c]);
      }
      const double b = best[p.label_index];
      p.confidence = second >= 1e300 ? 1.0 : (second - b) / std::max(1e-12, second + b);
      break;
    }
    case GestureClassifierKind::kTree: {
      const TreeNode& leaf = model_.tree[PredictTree(model_.tree, f.moments)];
      p.label_index = leaf.label;
      const double total = std::accumulate(leaf.counts.begin(), leaf.counts.end(), 0.0);
      p.confidence = total > 0 ? leaf.counts[leaf.label] / total : 0;
      break;
    }
    case GestureClassifierKind::kSvm: {
      if (f.appearance.size() != model_.feature_mean.size()) {
        throw InvalidArgument("GestureClassifier::Predict: appearance has " + std::to_string(f.appearance.size()) +
                              " values, the model expects " + std::to_string(model_.feature_mean.size()));
      }
      const cv::Mat row = Standardise(f.appearance, model_);
      p.label_index = std::clamp(static_cast<int>(std::lround(svm_->predict(row))), 0, classes - 1);
      // Confidence: the winner's share of the one-vs-one votes (k - 1 at most), recomputed from the
      // decision functions as cv::ml::SVM counts them (pairs i < j of the sorted class labels; a
      // positive sum votes for i).
      const cv::Mat sv = svm_->getSupportVectors();
      std::vector<double> kernel(static_cast<size_t>(sv.rows));
      const double gamma = svm_->getGamma();
      for (int i = 0; i < sv.rows; ++i) kernel[i] = std::exp(-gamma * cv::norm(row, sv.row(i), cv::NORM_L2SQR));
      std::vector<int> votes(classes, 0);
      int pair = 0;
      for (int i = 0; i < classes; ++i) {
        for (int j = i + 1; j < classes; ++j, ++pair) {
          cv::Mat alpha, svidx;
          const double rho = svm_->getDecisionFunction(pair, alpha, svidx);
          double sum = -rho;
          for (int k = 0; k < static_cast<int>(svidx.total()); ++k) {
            sum += alpha.at<double>(k) * kernel[svidx.at<int>(k)];
          }
          ++votes[sum > 0 ? i : j];
        }
      }
      p.confidence = classes > 1 ? double(votes[p.label_index]) / double(classes - 1) : 1.0;
      break;
    }
  }
  p.label = model_.labels[p.label_index];
  return p;
}

}  // namespace rgbdhand
