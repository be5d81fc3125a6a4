#pragma once

// JSON building blocks shared by the io writers (hand_json.cpp, frame_result_json.cpp): numbers
// rounded to a number of decimals (NaN -> null), points as arrays, one hand as an object.

#include <optional>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "rgbdhand/hand.h"
#include "rgbdhand/hand_json.h"

namespace rgbdhand::internal {

using Json = nlohmann::ordered_json;

Json Num(double v, int decimals);
Json Pt(const cv::Point2d& p, int decimals);
Json Pt3(const cv::Point3d& p, int decimals);
/// One hand; `id` is written as its "id" (the hand's own id when not given).
Json HandObject(const HandObservation& h, const HandJsonOptions& options, std::optional<int> id = std::nullopt);

}  // namespace rgbdhand::internal
