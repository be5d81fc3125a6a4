// The main job's stages (issue 8). Analyze() runs the per-frame stages and is const; Track() adds
// the tracker's ids, smoothed gestures and events in capture order.

#include "rgbdhand/pipeline.h"

#include <algorithm>
#include <chrono>
#include <map>
#include <cmath>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/error.h"
#include "rgbdhand/gesture_classifier.h"
#include "rgbdhand/gesture_model_io.h"
#include "rgbdhand/object_model_io.h"
#include "rgbdhand/objects.h"
#include "rgbdhand/skeleton_io.h"
#include "rgbdhand/skin_io.h"

namespace rgbdhand {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/// The gesture the finger count alone suggests (the synthetic gestures' names).
std::string GestureFromFingerCount(int fingers) {
  switch (fingers) {
    case 0: return "fist";
    case 1: return "point";
    case 2: return "v";
    case 3: return "three";
    case 4: return "four";
    default: return "open";
  }
}

std::vector<std::string> SplitList(const std::string& list) {
  std::vector<std::string> out;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ',');) {
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

/// Throws InvalidArgument naming the frame when `image` is not `type` at the camera's size.
void CheckImage(const std::string& where, const char* what, const cv::Mat& image, int type, const char* type_name,
                const CameraIntrinsics& camera) {
  if (image.type() != type) throw InvalidArgument(where + ": " + what + " must be " + type_name);
  if (image.size() != camera.size()) {
    std::ostringstream os;
    os << where << ": " << what << " is " << image.cols << "x" << image.rows << " but the calibration says "
       << camera.width << "x" << camera.height;
    throw InvalidArgument(os.str());
  }
}

void CheckFrame(const RgbdFrame& frame) {
  const std::string where = "frame " + std::to_string(frame.index);
  if (frame.depth.empty()) throw InvalidArgument(where + ": no depth image");
  CheckImage(where, "depth", frame.depth, CV_16UC1, "CV_16UC1 (16-bit)", frame.calibration.depth);
  if (frame.has_color()) CheckImage(where, "colour", frame.color, CV_8UC3, "CV_8UC3 (8-bit BGR)", frame.calibration.color);
}

}  // namespace

std::string ToString(PlaneMode mode) {
  switch (mode) {
    case PlaneMode::kNone: return "none";
    case PlaneMode::kFit: return "fit";
    case PlaneMode::kGiven: return "given";
  }
  return "none";
}

std::optional<PlaneMode> PlaneModeFromString(std::string_view name) {
  if (name == "none") return PlaneMode::kNone;
  if (name == "fit") return PlaneMode::kFit;
  if (name == "given") return PlaneMode::kGiven;
  return std::nullopt;
}

TrackerParams PeopleTrackerParams() {
  TrackerParams p;
  p.gate_m = 0.5;
  p.max_gate_m = 1.0;
  p.person_mismatch_m = 0;
  p.confirm_hits = 1;
  p.measurement_noise_m = 0.04;
  p.process_noise_accel = 2.0;
  p.gesture_window = 1;
  p.gesture_min_frames = 1;
  return p;
}

std::vector<std::string> PipelineConfig::Validate() const {
  std::vector<std::string> problems;
  auto add = [&](const std::string& prefix, const std::vector<std::string>& list) {
    for (const std::string& p : list) problems.push_back(prefix + p);
  };
  add("hole_filling.params.", hole_filling.params.Validate());
  add("registration.params.", registration.params.Validate());
  add("skin.params.", skin.params.Validate());
  add("segmentation.", segmentation.Validate());
  add("features.curve.", features.curve.Validate());
  add("features.fingers.", features.fingers.Validate());
  add("pointing.params.", pointing.params.Validate());
  add("pointing.plane_fit.", pointing.plane_fit.Validate());
  add("pointing.ray.", pointing.ray.Validate());
  add("tracking.params.", tracking.params.Validate());
  add("tracking.people_params.", tracking.people_params.Validate());
  add("objects.segment.", objects.segment.Validate());
  add("skeleton.params.", skeleton.params.Validate());
  if (!(objects.min_confidence >= 0 && objects.min_confidence <= 1)) {
    problems.push_back("objects.min_confidence must be in [0, 1]");
  }
  if (!(classification.min_confidence >= 0 && classification.min_confidence <= 1)) {
    problems.push_back("classification.min_confidence must be in [0, 1]");
  }
  if (pointing.max_candidate_fingers < 1 || pointing.max_candidate_fingers > 5) {
    problems.push_back("pointing.max_candidate_fingers must be in 1..5");
  }
  if (!(pointing.region_step_m > 0 && pointing.region_step_m <= 1)) {
    problems.push_back("pointing.region_step_m must be in (0, 1]");
  }
  if (pointing.plane == PlaneMode::kGiven) {
    const cv::Vec3d n(pointing.given_plane[0], pointing.given_plane[1], pointing.given_plane[2]);
    if (!(cv::norm(n) > 1e-9) || !std::isfinite(pointing.given_plane[3])) {
      problems.push_back("pointing.given_plane needs a non-zero normal [nx, ny, nz, d]");
    }
  }
  if (skin.enabled && IsDynamic(skin.params.method)) {
    problems.push_back("skin.params.method " + ToString(skin.params.method) +
                       " needs a face sample per frame, which run does not take yet: use hsv, ycbcr, fix, fixhue, "
                       "histogram or forest");
  }
  if (skin.enabled && NeedsModel(skin.params.method) && skin.model.empty()) {
    problems.push_back("skin.model: the method " + ToString(skin.params.method) + " needs a model file (train skin)");
  }
  return problems;
}

namespace {

/// The colour skin mask brought into the depth frame over the hands' object search regions only
/// (zero elsewhere): CV_8UC1 at depth size.
cv::Mat SkinAtDepthAroundHands(const RgbdFrame& frame, const cv::Mat& skin_mask_color,
                               const std::vector<HandResult>& hands, double search_radius_m) {
  const cv::Rect frame_rect(0, 0, frame.depth.cols, frame.depth.rows);
  cv::Rect roi;
  for (const HandResult& hr : hands) {
    const double z = hr.hand.palm_center_m.z;
    const int r = (std::isfinite(z) && z > 0.05)
                      ? static_cast<int>(std::ceil(frame.calibration.depth.fx * search_radius_m / z))
                      : std::max(frame.depth.cols, frame.depth.rows);
    const cv::Rect box(hr.hand.bbox_px.x - r, hr.hand.bbox_px.y - r, hr.hand.bbox_px.width + 2 * r,
                       hr.hand.bbox_px.height + 2 * r);
    roi = roi.empty() ? box : (roi | box);
  }
  roi &= frame_rect;
  cv::Mat out = cv::Mat::zeros(frame.depth.size(), CV_8UC1);
  if (roi.empty()) return out;
  SkinMaskAtDepth(frame.depth, frame.depth_unit_m, frame.calibration, skin_mask_color, roi).copyTo(out(roi));
  return out;
}

}  // namespace

struct Pipeline::Impl {
  PipelineConfig config;
  HandSegmenter segmenter;
  std::optional<SkinDetector> skin;
  std::optional<GestureClassifier> classifier;
  std::optional<ObjectClassifier> object_classifier;
  ObjectSegmentParams object_segment;  ///< The model's when there is one.
  std::vector<std::string> pointing_gestures;
  std::optional<SkeletonEstimator> skeleton;
  std::optional<HandTracker> tracker;
  std::optional<HandTracker> people_tracker;
  int processed = 0;
  std::optional<int64_t> last_timestamp_us;

  explicit Impl(PipelineConfig c) : config(std::move(c)), segmenter(config.segmentation) {
    if (config.skin.enabled) {
      std::shared_ptr<const SkinModel> model;
      if (!config.skin.model.empty()) model = std::make_shared<const SkinModel>(LoadSkinModel(config.skin.model));
      skin.emplace(config.skin.params, model);
    }
    if (config.classification.enabled && !config.classification.model.empty()) {
      classifier.emplace(LoadGestureModel(config.classification.model));
    }
    if (config.objects.enabled) {
      object_segment = config.objects.segment;
      if (!config.objects.model.empty()) {
        object_classifier.emplace(LoadObjectModel(config.objects.model));
        object_segment = object_classifier->model().segment;
      }
    }
    if (config.skeleton.enabled) {
      std::shared_ptr<UpperBodyDetector> detector;
      if (config.skeleton.params.upper_body != UpperBodySource::kOff)
        detector = LoadHaarUpperBodyDetector(config.skeleton.cascade);
      skeleton.emplace(config.skeleton.params, std::move(detector));
    }
    pointing_gestures = SplitList(config.pointing.gestures);
    if (config.tracking.enabled) tracker.emplace(config.tracking.params);
    if (config.tracking.enabled && config.tracking.people) people_tracker.emplace(config.tracking.people_params);
  }

  bool IsPointingGesture(const std::string& gesture) const {
    return std::find(pointing_gestures.begin(), pointing_gestures.end(), gesture) != pointing_gestures.end();
  }
  /// A hand whose ray is reported: a pointing gesture, or one finger.
  bool Points(const std::string& gesture, int finger_count) const {
    return IsPointingGesture(gesture) || (config.pointing.one_finger && finger_count == 1);
  }
  /// A hand whose ray is estimated (the tracker's smoothing may make it a pointing hand).
  bool RayCandidate(const HandObservation& hand) const {
    return IsPointingGesture(hand.gesture) ||
           (hand.finger_count >= 1 && hand.finger_count <= config.pointing.max_candidate_fingers);
  }
};

Pipeline::Pipeline(PipelineConfig config) {
  ThrowIfInvalid(config.Validate(), "pipeline config");
  impl_ = std::make_unique<Impl>(std::move(config));
}
Pipeline::~Pipeline() = default;
Pipeline::Pipeline(Pipeline&&) noexcept = default;
Pipeline& Pipeline::operator=(Pipeline&&) noexcept = default;

const PipelineConfig& Pipeline::config() const { return impl_->config; }

void Pipeline::Reset() {
  if (impl_->tracker) impl_->tracker->Reset();
  if (impl_->people_tracker) impl_->people_tracker->Reset();
  impl_->processed = 0;
  impl_->last_timestamp_us.reset();
}

FrameResult Pipeline::Analyze(const RgbdFrame& input) const {
  const auto t_total = Clock::now();
  CheckFrame(input);
  const PipelineConfig& cfg = impl_->config;
  FrameResult result;
  result.frame = input.index;
  result.timestamp_us = input.timestamp_us;

  RgbdFrame frame = input;  // shallow: images shared unless a stage replaces them
  if (cfg.hole_filling.enabled) {
    const auto t0 = Clock::now();
    frame.depth = FillDepthHoles(input.depth, cfg.hole_filling.params).depth;
    result.timing_ms.hole_filling = MsSince(t0);
  }
  const bool metric = frame.depth_unit_m > 0;
  if (cfg.registration.enabled && frame.has_color() && metric) {
    const auto t0 = Clock::now();
    result.registered_color = ColorAtDepth(frame.depth, frame.color, frame.calibration, cfg.registration.params);
    result.timing_ms.registration = MsSince(t0);
  }
  cv::Mat skin_mask;
  if (impl_->skin && frame.has_color()) {
    const auto t0 = Clock::now();
    skin_mask = impl_->skin->Detect(frame.color).mask;
    result.timing_ms.skin = MsSince(t0);
  }

  SegmentationResult seg = impl_->segmenter.Segment(frame, skin_mask);
  result.timing_ms.people = seg.timings.people_ms;
  result.timing_ms.hands = seg.timings.hands_ms;
  result.person_labels = seg.person_labels;
  for (const Person& p : seg.people) {
    result.people.push_back({.id = p.id, .bbox_px = p.bbox_px, .distance_m = p.depth_m, .hand_ids = {}, .skeleton = {}});
  }
  std::vector<std::optional<HandAssignment>> arms(seg.hands.size());
  if (impl_->skeleton) {
    const auto t0 = Clock::now();
    SkeletonResult sk = impl_->skeleton->Estimate(frame, seg);
    for (Skeleton& s : sk.skeletons) {
      for (PersonSummary& p : result.people)
        if (p.id == s.person_id) p.skeleton = std::move(s);
    }
    for (size_t i = 0; i < sk.hands.size() && i < seg.hands.size(); ++i) {
      if (sk.hands[i].person_id > 0) seg.hands[i].person_id = sk.hands[i].person_id;
      arms[i] = sk.hands[i];
    }
    result.timing_ms.skeleton = MsSince(t0);
  }
  if (metric) {
    // The centre a people tracker follows: the torso joint, else the box centre at the median depth.
    for (PersonSummary& p : result.people) {
      if (p.skeleton && (*p.skeleton)[BodyJoint::kTorso].found()) {
        p.position_m = (*p.skeleton)[BodyJoint::kTorso].m;
      } else if (std::isfinite(p.distance_m)) {
        p.position_m = BackProject(frame.calibration.depth, p.bbox_px.x + 0.5 * (p.bbox_px.width - 1),
                                   p.bbox_px.y + 0.5 * (p.bbox_px.height - 1), p.distance_m);
      }
    }
  }

  const HandDepth hand_depth{.depth = frame.depth, .depth_unit_m = frame.depth_unit_m,
                             .intrinsics = frame.calibration.depth};
  result.hands.reserve(seg.hands.size());
  for (size_t i = 0; i < seg.hands.size(); ++i) {
    HandResult hr;
    hr.hand = std::move(seg.hands[i]);
    hr.arm = arms[i];
    result.hands.push_back(std::move(hr));
  }

  if (cfg.features.enabled) {
    const auto t0 = Clock::now();
    for (HandResult& hr : result.hands) {
      const CenterDistanceCurve curve = ComputeCenterDistanceCurve(hr.hand, cfg.features.curve);
      const std::vector<FingerSegment> segments = FindFingers(curve, cfg.features.fingers);
      hr.hand.fingertips = MakeFingertips(curve, segments, hr.hand, hand_depth);
      hr.hand.finger_count = static_cast<int>(hr.hand.fingertips.size());
    }
    result.timing_ms.features = MsSince(t0);
  }

  if (cfg.classification.enabled) {
    const auto t0 = Clock::now();
    for (HandResult& hr : result.hands) {
      if (impl_->classifier) {
        const GesturePrediction p = impl_->classifier->Predict(GestureInput{.hand = hr.hand, .depth = hand_depth});
        hr.hand.gesture = p.confidence >= cfg.classification.min_confidence ? p.label : "unknown";
        hr.hand.gesture_confidence = p.confidence;
      } else if (cfg.features.enabled) {
        hr.hand.gesture = GestureFromFingerCount(hr.hand.finger_count);
        hr.hand.gesture_confidence = 1.0;
      }
      hr.frame_gesture = hr.hand.gesture;
      hr.frame_gesture_confidence = hr.hand.gesture_confidence;
    }
    result.timing_ms.classification = MsSince(t0);
  }

  if (cfg.objects.enabled && metric && !result.hands.empty()) {
    const auto t0 = Clock::now();
    ObjectContext ctx{.depth = frame.depth, .depth_unit_m = frame.depth_unit_m,
                      .intrinsics = frame.calibration.depth, .skin_at_depth = {},
                      .color_at_depth = result.registered_color};
    if (impl_->object_classifier && impl_->object_classifier->model().features.color_channel) {
      ctx.color = PointingColorOf(frame);  // validated: CV_8UC3 at the colour size
    }
    if (!skin_mask.empty()) ctx.skin_at_depth = SkinAtDepthAroundHands(frame, skin_mask, result.hands,
                                                                       impl_->object_segment.search_radius_m);
    for (const HandResult& hr : result.hands) {
      std::optional<DetectedObject> obj = SegmentHeldObject(ctx, hr.hand, impl_->object_segment);
      if (!obj) continue;
      if (impl_->object_classifier) {
        impl_->object_classifier->Classify(ctx, *obj);
        if (obj->confidence < cfg.objects.min_confidence) obj->category = "unknown";
      }
      result.objects.push_back({.object = std::move(*obj), .hand_track_id = 0});
    }
    result.timing_ms.objects = MsSince(t0);
  }

  if (cfg.pointing.enabled && metric) {
    const auto t0 = Clock::now();
    cv::Mat hand_labels;  // built lazily: the plane fit and the ray march ignore the hands
    // The colour frame refines the finger's direction (PointingParams::color_refine).
    const PointingColor pointing_color = PointingColorOf(frame);
    cv::Mat regions;
    bool plane_tried = false;
    for (HandResult& hr : result.hands) {
      if (!impl_->RayCandidate(hr.hand)) continue;
      const PointingEstimate ray = EstimatePointing(hr.hand, frame.depth, frame.depth_unit_m,
                                                    frame.calibration.depth, cfg.pointing.params, pointing_color);
      if (!ray.found) continue;
      PointingResult pr{.ray = ray, .plane_hit_m = std::nullopt, .surface_hit = std::nullopt};
      if (hand_labels.empty()) {
        std::vector<HandObservation> hands;
        for (const HandResult& h : result.hands) hands.push_back(h.hand);
        hand_labels = PaintHandLabels(hands, frame.depth.size());
      }
      if (!plane_tried) {
        plane_tried = true;
        if (cfg.pointing.plane == PlaneMode::kFit) {
          result.plane = FitDominantPlane(frame.depth, frame.depth_unit_m, frame.calibration.depth,
                                          cfg.pointing.plane_fit, hand_labels);
        } else if (cfg.pointing.plane == PlaneMode::kGiven) {
          cv::Vec3d n(cfg.pointing.given_plane[0], cfg.pointing.given_plane[1], cfg.pointing.given_plane[2]);
          const double len = cv::norm(n);
          result.plane = Plane{.normal = n / len, .d = cfg.pointing.given_plane[3] / len, .inliers = 0};
        }
      }
      if (result.plane) pr.plane_hit_m = IntersectRayPlane(ray.origin_m, ray.direction, *result.plane);
      if (cfg.pointing.march) {
        pr.surface_hit = MarchRay(ray.origin_m, ray.direction, frame.depth, frame.depth_unit_m,
                                  frame.calibration.depth, cfg.pointing.ray, {}, hand_labels);
        if (pr.surface_hit) {
          // Region ids from a half-resolution labelling (a quarter of the cost; regions are large).
          if (regions.empty()) {
            cv::Mat half;
            cv::resize(frame.depth, half, cv::Size((frame.depth.cols + 1) / 2, (frame.depth.rows + 1) / 2), 0, 0,
                       cv::INTER_NEAREST);
            regions = LabelDepthRegions(half, frame.depth_unit_m, 2 * cfg.pointing.region_step_m);
          }
          const cv::Point q(std::clamp(pr.surface_hit->pixel.x / 2, 0, regions.cols - 1),
                            std::clamp(pr.surface_hit->pixel.y / 2, 0, regions.rows - 1));
          pr.surface_hit->region_id = regions.at<int>(q);
        }
      }
      hr.pointing = pr;
    }
    result.timing_ms.pointing = MsSince(t0);
  }
  result.timing_ms.total = MsSince(t_total);
  return result;
}

void Pipeline::Track(FrameResult& result) {
  Impl& im = *impl_;
  if (im.last_timestamp_us) {
    if (result.timestamp_us == *im.last_timestamp_us) {
      result.warnings.push_back("frame " + std::to_string(result.frame) + ": timestamp " +
                                std::to_string(result.timestamp_us) + " us repeats the previous frame's");
    } else if (result.timestamp_us < *im.last_timestamp_us) {
      result.warnings.push_back("frame " + std::to_string(result.frame) + ": timestamp " +
                                std::to_string(result.timestamp_us) + " us is earlier than the previous frame's (" +
                                std::to_string(*im.last_timestamp_us) + " us)");
    }
  }
  im.last_timestamp_us = result.timestamp_us;
  const int step = im.processed++;
  std::map<int, int> person_track;  // frame-local person id -> person track id
  double people_tracking_ms = 0;
  if (im.people_tracker) {
    const auto t0 = Clock::now();
    std::vector<TrackerDetection> detections;
    detections.reserve(result.people.size());
    for (const PersonSummary& p : result.people) {
      TrackerDetection d;
      d.position_m = p.position_m;
      d.position_px = {p.bbox_px.x + 0.5 * p.bbox_px.width, p.bbox_px.y + 0.5 * p.bbox_px.height};
      detections.push_back(d);
    }
    TrackerUpdate update = im.people_tracker->Update(step, result.timestamp_us, detections);
    for (size_t i = 0; i < result.people.size(); ++i) result.people[i].track_id = update.detection_track_ids[i];
    person_track.clear();
    for (const PersonSummary& p : result.people) person_track[p.id] = p.track_id;
    for (TrackEvent& e : update.events) {
      if (e.type != "track_start" && e.type != "track_end") continue;
      e.type = e.type == "track_start" ? "person_start" : "person_end";
      e.frame = result.frame;
      result.events.push_back(std::move(e));
    }
    people_tracking_ms = MsSince(t0);
  }
  if (im.tracker) {
    const auto t0 = Clock::now();
    std::vector<TrackerDetection> detections;
    detections.reserve(result.hands.size());
    for (const HandResult& hr : result.hands) {
      std::optional<PointingTarget> target;
      // Only hands pointing in this very frame aim at a target (point_at needs a steady aim).
      if (hr.pointing && im.Points(hr.frame_gesture, hr.hand.finger_count)) {
        PointingTarget t{.origin_m = hr.pointing->ray.origin_m, .direction = hr.pointing->ray.direction,
                         .hit_m = std::nullopt, .region_id = -1, .target = ""};
        if (hr.pointing->surface_hit) {
          t.hit_m = hr.pointing->surface_hit->point_m;
          t.region_id = hr.pointing->surface_hit->region_id;
          t.target = "surface";
        } else if (hr.pointing->plane_hit_m) {
          t.hit_m = hr.pointing->plane_hit_m;
          t.target = "plane";
        }
        target = t;
      }
      detections.push_back(DetectionFromHand(hr.hand, target));
      // Person ids that mean the same person over frames (frame-local ones do not), or none.
      if (im.people_tracker) {
        const auto it = person_track.find(hr.hand.person_id);
        detections.back().person_id = it != person_track.end() ? it->second : 0;
      }
    }
    // The tracker counts steps of processed frames, so --every N does not look like dropouts.
    TrackerUpdate update = im.tracker->Update(step, result.timestamp_us, detections);
    for (size_t i = 0; i < result.hands.size(); ++i) result.hands[i].track_id = update.detection_track_ids[i];
    for (TrackEvent& e : update.events) e.frame = result.frame;
    for (const TrackState& t : update.tracks) {
      if (t.detection_index < 0 || t.detection_index >= static_cast<int>(result.hands.size())) continue;
      HandResult& hr = result.hands[t.detection_index];
      if (t.confirmed && !t.gesture.empty()) {
        hr.hand.gesture = t.gesture;
        hr.hand.gesture_confidence = t.gesture_confidence;
      }
    }
    result.tracked = true;
    result.tracks = std::move(update.tracks);
    for (TrackEvent& e : update.events) result.events.push_back(std::move(e));
    result.timing_ms.tracking = MsSince(t0) + people_tracking_ms;
    result.timing_ms.total += result.timing_ms.tracking;
  }
  // Rays are kept for pointing hands only (the smoothed gesture decides when there is one).
  for (HandResult& hr : result.hands) {
    if (hr.pointing && !im.Points(hr.hand.gesture, hr.hand.finger_count)) hr.pointing.reset();
  }
  for (ObjectResult& o : result.objects) {
    for (const HandResult& hr : result.hands) {
      if (hr.hand.id == o.object.hand_id) o.hand_track_id = hr.track_id;
    }
  }
  for (PersonSummary& p : result.people) {
    p.hand_ids.clear();
    for (const HandResult& hr : result.hands) {
      if (hr.hand.person_id == p.id) p.hand_ids.push_back(im.tracker ? hr.track_id : hr.hand.id);
    }
  }
}

std::vector<TrackEvent> Pipeline::Finish(int last_frame, int64_t timestamp_us) {
  if (!impl_->tracker) return {};
  std::vector<TrackEvent> events = impl_->tracker->Finish(impl_->processed, timestamp_us);
  if (impl_->people_tracker) {
    for (TrackEvent& e : impl_->people_tracker->Finish(impl_->processed, timestamp_us)) {
      if (e.type != "track_end") continue;
      e.type = "person_end";
      events.push_back(std::move(e));
    }
  }
  for (TrackEvent& e : events) e.frame = last_frame;
  return events;
}

FrameResult Pipeline::Process(const RgbdFrame& frame) {
  FrameResult r = Analyze(frame);
  Track(r);
  return r;
}

}  // namespace rgbdhand
