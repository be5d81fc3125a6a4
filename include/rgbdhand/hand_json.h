#pragma once

/// \file hand_json.h  (target rgbdhand::io)
/// Hands as JSON text: one object per hand, and one `hands.jsonl` line per frame (issue 5; reused
/// by the main job). Pixels are depth-image coordinates, metres in the depth camera frame; a value
/// that is not known (NaN, e.g. metric fields of relative depth) is written as null.
///
/// Per hand: id, person_id, bbox [x, y, w, h], palm_center_px [x, y], palm_center_m [x, y, z],
/// palm_radius_px, palm_radius_m, mean_depth_m, mean_depth_units, area_px, area_m2,
/// wrist {found, a [x, y], b [x, y]}, axis_dir [x, y], palm_center_dt_px, palm_center_erosion_px;
/// contour [[x, y], ...] when asked for; finger_count, fingertips [{px, m, angle_deg, length}] and
/// gesture, gesture_confidence when recognition has filled them in.

#include <cstdint>
#include <string>
#include <vector>

#include "rgbdhand/hand.h"

namespace rgbdhand {

struct HandJsonOptions {
  bool contour = false;  ///< Include the contour points.
  int decimals = 3;      ///< Digits after the point for pixels; metres get decimals + 3; 0..9.
  bool recognition = false;  ///< Always write finger_count, fingertips, gesture, gesture_confidence
                             ///< (else only when recognition filled them in).
};

/// One hand as a JSON object (no newline).
std::string HandToJson(const HandObservation& hand, const HandJsonOptions& options = {});

/// One hands.jsonl line (no newline): {"frame": i, "timestamp_us": t, "hands": [...]}.
std::string FrameHandsToJson(int frame, int64_t timestamp_us, const std::vector<HandObservation>& hands,
                             const HandJsonOptions& options = {});

}  // namespace rgbdhand
