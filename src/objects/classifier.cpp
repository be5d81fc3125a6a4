// Object classifier (issue 9; docs/objects.md): standardised features, one linear SVM per label
// (one vs rest, cv::ml::SVM with the LINEAR kernel), kept as explicit weights so that prediction is
// a matrix-vector product and a loaded model can be validated field by field.

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include <opencv2/ml.hpp>

#include "internal/rng.h"
#include "objects_internal.h"
#include "rgbdhand/error.h"
#include "rgbdhand/objects.h"

namespace rgbdhand {

std::vector<std::string> ObjectTrainParams::Validate() const {
  std::vector<std::string> e;
  if (!std::isfinite(svm_c)) e.push_back("svm_c must be finite");
  if (!(auto_folds >= 2 && auto_folds <= 20))
    e.push_back("auto_folds must be in [2, 20] (got " + std::to_string(auto_folds) + ")");
  if (!(scalar_weight >= 1 && scalar_weight <= 100))
    e.push_back("scalar_weight must be in [1, 100] (got " + std::to_string(scalar_weight) + ")");
  return e;
}

std::vector<std::string> ObjectModel::Validate() const {
  std::vector<std::string> e;
  for (const std::string& s : features.Validate()) e.push_back("features." + s);
  for (const std::string& s : segment.Validate()) e.push_back("segment." + s);
  if (labels.size() < 2) e.push_back("labels: at least 2 needed (got " + std::to_string(labels.size()) + ")");
  if (std::set<std::string>(labels.begin(), labels.end()).size() != labels.size())
    e.push_back("labels must be distinct");
  for (const std::string& l : labels)
    if (l.empty()) e.push_back("labels must not be empty strings");
  if (!e.empty()) return e;
  const int dims = features.Length();
  const int n = static_cast<int>(labels.size());
  if (static_cast<int>(feature_mean.size()) != dims || static_cast<int>(feature_scale.size()) != dims) {
    e.push_back("feature_mean and feature_scale must have " + std::to_string(dims) +
                " values for these feature params (got " + std::to_string(feature_mean.size()) + " and " +
                std::to_string(feature_scale.size()) + ")");
  } else {
    for (size_t i = 0; i < feature_mean.size(); ++i) {
      if (!std::isfinite(feature_mean[i]) || !std::isfinite(feature_scale[i]) || !(feature_scale[i] > 0)) {
        e.push_back("feature_mean/feature_scale: value " + std::to_string(i) +
                    " is not finite or the scale is not > 0");
        break;
      }
    }
  }
  if (svm_weights.type() != CV_32F || svm_weights.rows != n || svm_weights.cols != dims) {
    e.push_back("svm_weights must be CV_32F " + std::to_string(n) + "x" + std::to_string(dims) + " (got " +
                std::to_string(svm_weights.rows) + "x" + std::to_string(svm_weights.cols) + ")");
  } else if (!cv::checkRange(svm_weights)) {
    e.push_back("svm_weights must be finite");
  }
  if (svm_bias.type() != CV_32F || svm_bias.rows != n || svm_bias.cols != 1) {
    e.push_back("svm_bias must be CV_32F " + std::to_string(n) + "x1");
  } else if (!cv::checkRange(svm_bias)) {
    e.push_back("svm_bias must be finite");
  }
  return e;
}

ObjectModel TrainObjectClassifier(const std::vector<std::vector<float>>& features,
                                  const std::vector<std::string>& labels,
                                  const ObjectFeatureParams& feature_params,
                                  const ObjectSegmentParams& segment_params,
                                  const ObjectTrainParams& train_params) {
  constexpr const char* kFn = "TrainObjectClassifier";
  ThrowIfInvalid(feature_params.Validate(), std::string(kFn) + ": feature_params");
  ThrowIfInvalid(segment_params.Validate(), std::string(kFn) + ": segment_params");
  ThrowIfInvalid(train_params.Validate(), std::string(kFn) + ": train_params");
  if (features.empty() || features.size() != labels.size())
    throw InvalidArgument(std::string(kFn) + ": features and labels must be non-empty and of the same length (got " +
                          std::to_string(features.size()) + " and " + std::to_string(labels.size()) + ")");
  const int dims = feature_params.Length();
  for (size_t i = 0; i < features.size(); ++i) {
    if (static_cast<int>(features[i].size()) != dims)
      throw InvalidArgument(std::string(kFn) + ": features[" + std::to_string(i) + "] must have " +
                            std::to_string(dims) + " values (got " + std::to_string(features[i].size()) + ")");
  }
  ObjectModel model;
  model.features = feature_params;
  model.segment = segment_params;
  const std::set<std::string> label_set(labels.begin(), labels.end());
  model.labels.assign(label_set.begin(), label_set.end());
  if (model.labels.size() < 2)
    throw InvalidArgument(std::string(kFn) + ": at least 2 distinct labels needed (got " +
                          std::to_string(model.labels.size()) + ")");
  std::map<std::string, int> index;
  for (size_t i = 0; i < model.labels.size(); ++i) index[model.labels[i]] = static_cast<int>(i);

  const int n = static_cast<int>(features.size());
  cv::Mat X(n, dims, CV_32F);
  for (int i = 0; i < n; ++i) std::copy(features[static_cast<size_t>(i)].begin(), features[static_cast<size_t>(i)].end(), X.ptr<float>(i));
  model.feature_mean.assign(static_cast<size_t>(dims), 0.f);
  model.feature_scale.assign(static_cast<size_t>(dims), 1.f);
  const int first_scalar = dims - feature_params.ScalarCount();
  for (int j = 0; j < dims; ++j) {
    double s = 0, ss = 0;
    for (int i = 0; i < n; ++i) s += X.at<float>(i, j);
    const double mean = s / n;
    for (int i = 0; i < n; ++i) ss += (X.at<float>(i, j) - mean) * (X.at<float>(i, j) - mean);
    const double sd = std::sqrt(ss / n);
    model.feature_mean[static_cast<size_t>(j)] = static_cast<float>(mean);
    const double weight = j >= first_scalar ? train_params.scalar_weight : 1.0;
    model.feature_scale[static_cast<size_t>(j)] = static_cast<float>((sd > 1e-6 ? sd : 1.0) / weight);
    for (int i = 0; i < n; ++i)
      X.at<float>(i, j) = static_cast<float>((X.at<float>(i, j) - mean) / model.feature_scale[static_cast<size_t>(j)]);
  }
  std::vector<int> y(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) y[static_cast<size_t>(i)] = index[labels[static_cast<size_t>(i)]];

  const int K = static_cast<int>(model.labels.size());
  model.svm_weights = cv::Mat::zeros(K, dims, CV_32F);
  model.svm_bias = cv::Mat::zeros(K, 1, CV_32F);
  for (int k = 0; k < K; ++k) {
    // One vs rest; the class is response 0 (OpenCV's decision value is positive for the smaller label).
    cv::Mat resp(n, 1, CV_32S);
    int pos = 0;
    for (int i = 0; i < n; ++i) {
      const bool is = y[static_cast<size_t>(i)] == k;
      resp.at<int>(i) = is ? 0 : 1;
      pos += is;
    }
    const int neg = n - pos;
    cv::Ptr<cv::ml::SVM> svm = cv::ml::SVM::create();
    svm->setType(cv::ml::SVM::C_SVC);
    svm->setKernel(cv::ml::SVM::LINEAR);
    svm->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER + cv::TermCriteria::EPS, 20000, 1e-5));
    cv::Mat weights = (cv::Mat_<double>(2, 1) << 0.5 * n / std::max(pos, 1), 0.5 * n / std::max(neg, 1));
    svm->setClassWeights(weights);
    cv::Ptr<cv::ml::TrainData> data = cv::ml::TrainData::create(X, cv::ml::ROW_SAMPLE, resp);
    if (pos == 0 || neg == 0) continue;  // cannot happen with >= 2 labels, kept for safety
    if (train_params.svm_c > 0) {
      svm->setC(train_params.svm_c);
      svm->train(data);
    } else {
      const auto rng_scope = internal::ScopedTheRng::WithState(0x0b1ec7);  // trainAuto's fold split
      svm->trainAuto(data, train_params.auto_folds);
    }
    const cv::Mat sv = svm->getSupportVectors();  // linear: one compressed vector per decision function
    cv::Mat alpha, svidx;
    const double rho = svm->getDecisionFunction(0, alpha, svidx);
    cv::Mat w = cv::Mat::zeros(1, dims, CV_64F);
    for (int i = 0; i < static_cast<int>(svidx.total()); ++i) {
      const int s = svidx.at<int>(i);
      cv::Mat row;
      sv.row(s).convertTo(row, CV_64F);
      w += alpha.at<double>(i) * row;
    }
    double b = -rho;
    // Make the score positive for the class (checked on the training set, robust to conventions).
    int agree = 0;
    for (int i = 0; i < n; ++i) {
      cv::Mat xi;
      X.row(i).convertTo(xi, CV_64F);
      const double s = xi.dot(w) + b;
      agree += ((s > 0) == (y[static_cast<size_t>(i)] == k));
    }
    if (agree < n - agree) {
      w = -w;
      b = -b;
    }
    w.convertTo(model.svm_weights.row(k), CV_32F);
    model.svm_bias.at<float>(k) = static_cast<float>(b);
  }
  model.training_samples = n;
  const ObjectClassifier clf(model);
  int correct = 0;
  for (int i = 0; i < n; ++i)
    correct += clf.Predict(features[static_cast<size_t>(i)]).label == labels[static_cast<size_t>(i)];
  model.training_accuracy = static_cast<double>(correct) / n;
  return model;
}

ObjectClassifier::ObjectClassifier(ObjectModel model) : model_(std::move(model)) {
  ThrowIfInvalid(model_.Validate(), "ObjectClassifier: model");
}

const ObjectModel& ObjectClassifier::model() const { return model_; }

ObjectPrediction ObjectClassifier::Predict(const std::vector<float>& x) const {
  const int dims = model_.svm_weights.cols;
  if (static_cast<int>(x.size()) != dims)
    throw InvalidArgument("ObjectClassifier::Predict: features must have " + std::to_string(dims) +
                          " values (got " + std::to_string(x.size()) + ")");
  const int K = model_.svm_weights.rows;
  thread_local std::vector<float> z;
  z.resize(static_cast<size_t>(dims));
  for (int j = 0; j < dims; ++j) {
    const auto u = static_cast<size_t>(j);
    z[u] = (x[u] - model_.feature_mean[u]) / model_.feature_scale[u];
  }
  ObjectPrediction out;
  out.scores.resize(static_cast<size_t>(K));
  int best = 0;
  for (int k = 0; k < K; ++k) {
    const float* w = model_.svm_weights.ptr<float>(k);
    double s = model_.svm_bias.at<float>(k);
    for (int j = 0; j < dims; ++j) s += double(w[j]) * z[static_cast<size_t>(j)];
    out.scores[static_cast<size_t>(k)] = s;
    if (s > out.scores[static_cast<size_t>(best)]) best = k;
  }
  double sum = 0;
  for (double s : out.scores) sum += std::exp(s - out.scores[static_cast<size_t>(best)]);
  out.label = model_.labels[static_cast<size_t>(best)];
  out.confidence = 1.0 / sum;
  return out;
}

void ObjectClassifier::Classify(const ObjectContext& ctx, DetectedObject& object) const {
  const ObjectPrediction pred = Predict(ObjectFeatures(ctx, object, model_.features));
  object.category = pred.label;
  object.confidence = pred.confidence;
  internal::SetObjectCenter(
      ctx, ObjectCenterPushM(pred.label, object.extent_m[0], model_.segment.center_push_fraction), object);
}

}  // namespace rgbdhand
