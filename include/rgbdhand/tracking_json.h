#pragma once

/// \file tracking_json.h  (target rgbdhand::io; needs nlohmann_json)
/// The tracker's output as JSON (issue 8; schema in docs/tracking.md). Metres are rounded to
/// 6 decimals (micrometres), pixels to 3, velocities to 4; NaN is written as null.
///
/// Objects are nlohmann::ordered_json (keys in the order written), the type the other io writers
/// use, so a frame writer can embed them; the *Line functions give finished text.
///
/// TrackEvent:  {"type", "track_id", "frame", "timestamp_us", "position_m": [x, y, z]}
///              + gesture_start / gesture_end: "gesture"
///              + point_at: "gesture", "target": "plane" | "surface", "target_m": [x, y, z] | null,
///                "region_id"
/// TrackState:  {"id", "confirmed", "coasting", "position_m", "velocity_mps", "position_sigma_m",
///               "position_px", "hits", "missed", "age", "person_id", "gesture",
///               "gesture_confidence", "finger_count", "detection_index"}
/// TrackerUpdate: {"frame", "timestamp_us", "dt_s", "dt_nominal", "frames_elapsed",
///                 "detection_track_ids": [...], "tracks": [...], "events": [...]}

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rgbdhand/tracking.h"

namespace rgbdhand {

nlohmann::ordered_json TrackEventToJson(const TrackEvent& event);
nlohmann::ordered_json TrackStateToJson(const TrackState& track);
/// `confirmed_only`: leave out the unconfirmed (tentative) tracks.
nlohmann::ordered_json TrackerUpdateToJson(const TrackerUpdate& update, bool confirmed_only = true);

/// One events.jsonl line per event (no newline).
std::string TrackEventToJsonLine(const TrackEvent& event);
/// One tracks.jsonl line per frame (no newline).
std::string TrackerUpdateToJsonLine(const TrackerUpdate& update, bool confirmed_only = true);

}  // namespace rgbdhand
