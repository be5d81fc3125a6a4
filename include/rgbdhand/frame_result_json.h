#pragma once

/// \file frame_result_json.h  (target rgbdhand::io)
/// One `rgbdhand run` JSON line per frame (schema: docs/run.md):
/// {"frame", "timestamp_us", "people": [{id, bbox_px, distance_m, hand_ids}],
///  "hands": [{id, person_id, bbox_px, palm_center_px, palm_center_m, palm_radius_m, ..., label,
///             fingertips, finger_count, gesture, gesture_confidence, frame_gesture, pointing}],
///  "objects": [{category, confidence, center_m, distance_m, hand_id, hand_label, center_px,
///               bbox_px, area_px}],
///  "events": [{type, track_id, frame, timestamp_us, ...}], "timing_ms": {stage: ms}, "warnings"?}
/// `id` is the track id when tracking is on (0 while a new hand is not yet confirmed), else the
/// frame-local label; `label` is always the frame-local label (the value in hand label images).
/// `pointing` is null for hands without a ray, else {origin_m, dir, tip_px, hit_m, plane_hit_m,
/// surface_hit_m, region_id}; hit_m is the surface hit when there is one, else the plane hit.
/// `objects` (objects stage on, else empty): one per hand holding something; hand_id follows the
/// hands' `id` (track id when tracking), hand_label the frame-local label; category is null without an
/// object model, "unknown" below objects.min_confidence.

#include <string>
#include <vector>

#include "rgbdhand/hand_json.h"
#include "rgbdhand/pipeline.h"

namespace rgbdhand {

struct FrameJsonOptions {
  HandJsonOptions hand;       ///< Decimals, contour on/off.
  bool timings = true;        ///< Include timing_ms.
  bool tracks = false;        ///< Include every live track (also coasting ones) as "tracks".
};

/// One line, no newline.
std::string FrameResultToJson(const FrameResult& result, const FrameJsonOptions& options = {});

/// Events alone as one line {"frame", "timestamp_us", "people": [], "hands": [], "events": [...]} (the
/// end-of-stream events of Pipeline::Finish).
std::string EventsToJsonLine(int frame, int64_t timestamp_us, const std::vector<TrackEvent>& events);

}  // namespace rgbdhand
