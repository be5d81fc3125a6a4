// libFuzzer target: model files (LoadSkinModel, skin_io.h; LoadGestureModel, gesture_model_io.h).
//
// Input: one selector byte (bit 0: 0 = skin model, 1 = gesture model; bit 1: file extension .yml
// or .json), then the model file. A model that loads is also used once (a skin detector on a small
// image, a gesture prediction on fixed features), because a model that loads but then crashes or
// throws something other than rgbdhand::Error at use is as much a bug as one that crashes the loader.

#include "fuzz_common.h"
#include "fixtures.h"
#include "rgbdhand/error.h"
#include "rgbdhand/gesture_classifier.h"
#include "rgbdhand/gesture_model_io.h"
#include "rgbdhand/hand_features.h"
#include "rgbdhand/skin.h"
#include "rgbdhand/skin_io.h"

namespace {

void UseSkinModel(const rgbdhand::SkinModel& model) {
  // A histogram detector builds a 2^24-entry colour table (about 0.5 s under ASan) that depends only
  // on the validated tables: use one once per bin count, so that the target stays fast.
  static std::vector<bool> histogram_used(257, false);
  if (model.method == rgbdhand::SkinMethod::kHistogram) {
    if (histogram_used[static_cast<size_t>(model.bins)]) return;
    histogram_used[static_cast<size_t>(model.bins)] = true;
  }
  rgbdhand::SkinParams params;
  params.method = model.method;
  const rgbdhand::SkinDetector detector(params, std::make_shared<const rgbdhand::SkinModel>(model));
  static const cv::Mat image = rgbdhand::fuzz::FixtureColor(0);
  const rgbdhand::SkinResult result = detector.Detect(image);
  if (result.mask.size() != image.size() || result.mask.type() != CV_8UC1) __builtin_trap();
}

void UseGestureModel(const rgbdhand::GestureModel& model) {
  const rgbdhand::GestureClassifier classifier(model);
  rgbdhand::GestureFeatures f;
  f.signature = {{-40, -20, 0.05}, {10, 25, 0.08}};
  f.moments.assign(rgbdhand::kMomentFeatureCount, 0.25);
  f.appearance.assign(model.feature_mean.size(), 0.5f);
  const rgbdhand::GesturePrediction p = classifier.Predict(f);
  if (p.label_index < 0 || p.label_index >= static_cast<int>(model.labels.size())) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const bool gesture = data[0] & 1;
  const std::filesystem::path file = rgbdhand::fuzz::WorkDir() / ((data[0] & 2) ? "model.json" : "model.yml");
  rgbdhand::fuzz::WriteBytes(file, data + 1, size - 1);
  try {
    if (gesture) {
      UseGestureModel(rgbdhand::LoadGestureModel(file));
    } else {
      UseSkinModel(rgbdhand::LoadSkinModel(file));
    }
  } catch (const rgbdhand::Error&) {
  }
  return 0;
}
