// The main job (issue 8): configuration as YAML, the pipeline on synthetic frames, the JSON schema,
// the overlay, and `rgbdhand run` end to end (outputs, bad input, determinism).

#include <sys/wait.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/error.h"
#include "rgbdhand/fakenect.h"
#include "rgbdhand/frame_result_json.h"
#include "rgbdhand/frame_source.h"
#include "rgbdhand/overlay.h"
#include "rgbdhand/pipeline.h"
#include "rgbdhand/pipeline_config.h"
#include "rgbdhand/recording.h"
#include "rgbdhand/rosbag_writer.h"
#include "rgbdhand/synth.h"
#include "rgbdhand/synth_objects.h"
#include "support/cli_runner.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;
using Json = nlohmann::json;

std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<Json> ReadJsonLines(const std::filesystem::path& p) {
  std::vector<Json> out;
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) out.push_back(Json::parse(line));
  }
  return out;
}

SynthParams TwoHandParams(int frames) {
  SynthParams p;
  p.frames = frames;
  p.hands_per_person = 2;
  p.people = 1;
  p.person_min_depth_m = 1.2;
  p.person_max_depth_m = 1.6;
  return p;
}

// ---- Configuration ---------------------------------------------------------------------------

TEST(PipelineConfig, PrintedDefaultsReadBackToTheSameConfig) {
  const std::string yaml = PipelineConfigToYaml(PipelineConfig{});
  PipelineConfig read;
  read.segmentation.sphere.radius_m = 0.5;  // must be overwritten by the document
  read.tracking.params.max_coast_frames = 99;
  ApplyPipelineYaml(read, yaml, "defaults");
  EXPECT_EQ(PipelineConfigToYaml(read), yaml);
  EXPECT_DOUBLE_EQ(read.segmentation.sphere.radius_m, 0.14);
  // Every key is printed.
  for (const std::string& key : PipelineConfigKeys()) {
    const std::string leaf = key.substr(key.rfind('.') + 1);
    EXPECT_THAT(yaml, HasSubstr(leaf + ":")) << key;
  }
  EXPECT_GT(PipelineConfigKeys().size(), 150u);
}

TEST(PipelineConfig, PartialFileChangesOnlyItsKeys) {
  PipelineConfig c;
  ApplyPipelineYaml(c,
                    "segmentation:\n  method: band\n  sphere:\n    radius_m: 0.2\n"
                    "pointing:\n  plane: given\n  given_plane: [0, -1, 0, 0.8]\ntracking:\n  enabled: false\n",
                    "test.yml");
  EXPECT_EQ(c.segmentation.method, SegmentMethod::kBand);
  EXPECT_DOUBLE_EQ(c.segmentation.sphere.radius_m, 0.2);
  EXPECT_EQ(c.pointing.plane, PlaneMode::kGiven);
  EXPECT_DOUBLE_EQ(c.pointing.given_plane[3], 0.8);
  EXPECT_FALSE(c.tracking.enabled);
  EXPECT_DOUBLE_EQ(c.segmentation.band.offset_m, BandParams{}.offset_m);
}

TEST(PipelineConfig, ErrorsNameTheKey) {
  PipelineConfig c;
  auto expect_error = [&](const std::string& yaml, const std::string& part) {
    try {
      ApplyPipelineYaml(c, yaml, "my.yml");
      ADD_FAILURE() << "accepted: " << yaml;
    } catch (const InvalidArgument& e) {
      EXPECT_THAT(e.what(), HasSubstr(part)) << yaml;
      EXPECT_THAT(e.what(), HasSubstr("my.yml")) << yaml;
    }
  };
  expect_error("segmentation:\n  sphere:\n    radius: 0.1\n", "segmentation.sphere.radius");
  expect_error("segmentaton:\n  method: band\n", "unknown key 'segmentaton'");
  expect_error("segmentation:\n  method: cube\n", "segmentation.method");
  expect_error("segmentation:\n  sphere:\n    radius_m: abc\n", "segmentation.sphere.radius_m");
  expect_error("segmentation:\n  sphere:\n    radius_m: -1\n", "radius_m");
  expect_error("tracking:\n  params:\n    max_coast_frames: 5\n", "max_coast_frames");
  expect_error("pointing: [1, 2]\n", "pointing");
  expect_error("a: [unclosed\n", "not valid YAML");
  // A failed document leaves the config untouched.
  EXPECT_EQ(PipelineConfigToYaml(c), PipelineConfigToYaml(PipelineConfig{}));
}

TEST(PipelineConfig, OverridesAndFiles) {
  PipelineConfig c;
  ApplyPipelineOverride(c, "segmentation.sphere.radius_m=0.12");
  ApplyPipelineOverride(c, "pointing.params.method=histogram");
  ApplyPipelineOverride(c, "classification.model=");
  EXPECT_DOUBLE_EQ(c.segmentation.sphere.radius_m, 0.12);
  EXPECT_EQ(c.pointing.params.method, PointingMethod::kProjectionHistogram);
  EXPECT_THROW(ApplyPipelineOverride(c, "segmentation.sphere.radius_m"), InvalidArgument);
  EXPECT_THROW(ApplyPipelineOverride(c, "nope.key=1"), InvalidArgument);

  test::TempDir dir("pipeline_config");
  EXPECT_THROW(LoadPipelineConfig(dir / "missing.yml"), IoError);
  std::ofstream(dir / "c.yml") << "# a comment only\n";
  EXPECT_EQ(PipelineConfigToYaml(LoadPipelineConfig(dir / "c.yml")), PipelineConfigToYaml(PipelineConfig{}));
}

// ---- The pipeline ------------------------------------------------------------------------------

TEST(Pipeline, FindsAndTracksTwoHandsWithStableIds) {
  const SynthSequence seq(TwoHandParams(24), PresetCalibration(CameraPreset::kKinectV2), 7);
  Pipeline pipeline{PipelineConfig{}};
  std::map<int, int> track_of_truth;  // truth hand id -> track id
  int frames_with_two = 0, switches = 0;
  for (int i = 0; i < seq.size(); ++i) {
    const SynthFrame f = seq.Render(i);
    const FrameResult r = pipeline.Process(f.frame);
    EXPECT_EQ(r.frame, i);
    EXPECT_TRUE(r.tracked);
    EXPECT_GT(r.timing_ms.total, 0);
    EXPECT_GE(r.timing_ms.total, r.timing_ms.people + r.timing_ms.hands);
    if (r.hands.size() == 2) ++frames_with_two;
    for (const HandResult& h : r.hands) {
      if (h.track_id == 0) continue;
      ASSERT_TRUE(h.hand.metric);
      // The truth hand nearest this hand.
      const HandGroundTruth* best = nullptr;
      double best_d = 0.12;
      for (const HandGroundTruth& t : f.ground_truth.hands) {
        const double d = cv::norm(h.hand.palm_center_m - cv::Point3d(t.palm_center_m));
        if (d < best_d) best_d = d, best = &t;
      }
      if (!best) continue;
      auto [it, fresh] = track_of_truth.emplace(best->id, h.track_id);
      if (!fresh && it->second != h.track_id) {
        ++switches;
        it->second = h.track_id;
      }
    }
  }
  EXPECT_GE(frames_with_two, 18);
  EXPECT_EQ(track_of_truth.size(), 2u);
  EXPECT_EQ(switches, 0);
  std::set<int> ids;
  for (const auto& [truth, track] : track_of_truth) ids.insert(track);
  EXPECT_EQ(ids.size(), 2u) << "each hand its own id";
  const std::vector<TrackEvent> end = pipeline.Finish(23, 1);
  EXPECT_GE(std::count_if(end.begin(), end.end(), [](const TrackEvent& e) { return e.type == "track_end"; }), 2);
}

TEST(Pipeline, PeopleKeepStableIdsAndHandsFollowThem) {
  SynthParams params = TwoHandParams(20);
  params.people = 2;
  params.hands_per_person = 1;
  const SynthSequence seq(params, PresetCalibration(CameraPreset::kKinectV2), 11);
  Pipeline pipeline{PipelineConfig{}};
  std::map<int, int> track_of_truth;  // truth person id -> person track id
  int switches = 0, starts = 0, frames_with_two = 0;
  for (int i = 0; i < seq.size(); ++i) {
    const SynthFrame f = seq.Render(i);
    const FrameResult r = pipeline.Process(f.frame);
    for (const TrackEvent& e : r.events) starts += e.type == "person_start";
    if (r.people.size() == 2) ++frames_with_two;
    std::map<int, int> track_of_label;
    for (const PersonSummary& p : r.people) {
      track_of_label[p.id] = p.track_id;
      ASSERT_GT(p.track_id, 0) << "people are confirmed on their first frame";
      ASSERT_TRUE(std::isfinite(p.position_m.z));
      // The truth person under the box centre.
      const cv::Point c(p.bbox_px.x + p.bbox_px.width / 2, p.bbox_px.y + p.bbox_px.height / 2);
      int truth = f.person_mask.at<uchar>(c);
      if (truth == 0) continue;
      auto [it, fresh] = track_of_truth.emplace(truth, p.track_id);
      if (!fresh && it->second != p.track_id) {
        ++switches;
        it->second = p.track_id;
      }
    }
    // The JSON's hand person_id is the person's track id.
    const Json j = Json::parse(FrameResultToJson(r));
    for (size_t h = 0; h < r.hands.size(); ++h) {
      const auto it = track_of_label.find(r.hands[h].hand.person_id);
      if (it != track_of_label.end()) {
        EXPECT_EQ(j["hands"][h]["person_id"].get<int>(), it->second);
      }
    }
    for (const Json& p : j["people"]) EXPECT_EQ(p["id"].get<int>(), track_of_label.at(p["label"].get<int>()));
  }
  EXPECT_GE(frames_with_two, 16);
  EXPECT_EQ(track_of_truth.size(), 2u);
  EXPECT_EQ(switches, 0);
  EXPECT_EQ(starts, 2);
  const std::vector<TrackEvent> end = pipeline.Finish(19, 1);
  EXPECT_EQ(std::count_if(end.begin(), end.end(), [](const TrackEvent& e) { return e.type == "person_end"; }), 2);

  PipelineConfig no_people;
  no_people.tracking.people = false;
  Pipeline plain{no_people};
  const FrameResult r = plain.Process(seq.Render(0).frame);
  for (const PersonSummary& p : r.people) EXPECT_EQ(p.track_id, 0);
}

TEST(Pipeline, SkeletonStageGivesJointsAndTiesHandsToPeopleAndArms) {
  SynthParams params = TwoHandParams(3);
  params.people = 2;
  const SynthSequence seq(params, PresetCalibration(CameraPreset::kKinectV2), 5);
  PipelineConfig config;
  config.skeleton.enabled = true;
  Pipeline pipeline{config};
  const SynthFrame f = seq.Render(2);
  const FrameResult r = pipeline.Process(f.frame);
  EXPECT_GT(r.timing_ms.skeleton, 0);
  ASSERT_EQ(r.people.size(), 2u);
  for (const PersonSummary& p : r.people) {
    ASSERT_TRUE(p.skeleton.has_value());
    // The true person under the estimated head, and the head within 5 cm of its truth.
    const JointEstimate& head = (*p.skeleton)[BodyJoint::kHead];
    ASSERT_TRUE(head.found());
    const int truth_id = f.person_mask.at<uchar>(cv::Point(cvRound(head.px.x), cvRound(head.px.y)));
    ASSERT_GT(truth_id, 0);
    const PersonGroundTruth& t = f.ground_truth.people[size_t(truth_id - 1)];
    EXPECT_LT(cv::norm(cv::Vec3d(head.m.x, head.m.y, head.m.z) - t.joints[size_t(BodyJoint::kHead)].position_m), 0.05);
    EXPECT_NEAR(p.position_m.z, (*p.skeleton)[BodyJoint::kTorso].m.z, 1e-9) << "people are tracked at the torso";
  }
  int tied = 0;
  for (const HandResult& h : r.hands) {
    ASSERT_TRUE(h.arm.has_value());
    EXPECT_EQ(h.arm->hand_id, h.hand.id);
    if (h.arm->person_id > 0) {
      ++tied;
      EXPECT_EQ(h.hand.person_id, h.arm->person_id);
    }
  }
  EXPECT_GE(tied, 3);
  const Json j = Json::parse(FrameResultToJson(r));
  for (const Json& p : j["people"]) {
    ASSERT_TRUE(p.contains("joints"));
    EXPECT_EQ(p["joints"].size(), size_t(kBodyJointCount));
    for (const char* key : {"px", "m", "confidence"}) EXPECT_TRUE(p["joints"]["left_shoulder"].contains(key)) << key;
  }
  for (const Json& h : j["hands"]) {
    EXPECT_TRUE(h["side"] == "left" || h["side"] == "right");
    EXPECT_TRUE(h.contains("arm_dir"));
  }
  EXPECT_TRUE(j["timing_ms"].contains("skeleton"));
  // Off by default: no joints in the JSON.
  Pipeline plain{PipelineConfig{}};
  const Json k = Json::parse(FrameResultToJson(plain.Process(f.frame)));
  for (const Json& p : k["people"]) EXPECT_FALSE(p.contains("joints"));
}

TEST(Pipeline, AnalyzeIsDeterministicAndStageSwitchesWork) {
  const SynthSequence seq(TwoHandParams(2), PresetCalibration(CameraPreset::kKinectV2), 9);
  const SynthFrame f = seq.Render(1);
  const Pipeline a{PipelineConfig{}};
  FrameResult r1 = a.Analyze(f.frame), r2 = a.Analyze(f.frame);
  r1.timing_ms = r2.timing_ms = {};
  EXPECT_EQ(FrameResultToJson(r1), FrameResultToJson(r2));
  EXPECT_FALSE(r1.tracked);

  PipelineConfig off;
  off.features.enabled = false;
  off.classification.enabled = false;
  off.pointing.enabled = false;
  off.tracking.enabled = false;
  Pipeline b{off};
  const FrameResult r = b.Process(f.frame);
  ASSERT_FALSE(r.hands.empty());
  for (const HandResult& h : r.hands) {
    EXPECT_TRUE(h.hand.fingertips.empty());
    EXPECT_TRUE(h.hand.gesture.empty());
    EXPECT_FALSE(h.pointing.has_value());
    EXPECT_EQ(h.track_id, 0);
  }
  EXPECT_EQ(r.timing_ms.features, 0);
  EXPECT_EQ(r.timing_ms.tracking, 0);
  EXPECT_FALSE(r.tracked);
}

TEST(Pipeline, PointingHandGetsARayThatHitsAGivenPlane) {
  SynthParams p;
  p.frames = 6;
  p.gestures = {Gesture::kPoint};
  p.person_min_depth_m = 1.2;
  p.person_max_depth_m = 1.5;
  const SynthSequence seq(p, PresetCalibration(CameraPreset::kKinectV2), 11);
  // The raised hands of the synthetic people point upwards, where the room has no ceiling: give one
  // (y = -1.5 m, the camera's y axis points down).
  PipelineConfig config;
  config.pointing.plane = PlaneMode::kGiven;
  config.pointing.given_plane = {0, 2, 0, -3};  // n . x = d, not normalised: y = -1.5
  Pipeline pipeline{config};
  int rays = 0, good = 0, hits = 0;
  for (int i = 0; i < seq.size(); ++i) {
    const SynthFrame f = seq.Render(i);
    const FrameResult r = pipeline.Process(f.frame);
    for (const HandResult& h : r.hands) {
      if (!h.pointing) continue;
      ++rays;
      EXPECT_NEAR(cv::norm(h.pointing->ray.direction), 1.0, 1e-9);
      if (h.pointing->plane_hit_m) {
        ++hits;
        EXPECT_NEAR(h.pointing->plane_hit_m->y, -1.5, 1e-9);
      }
      for (const HandGroundTruth& t : f.ground_truth.hands) {
        if (t.pointing_ray && !t.in_transition && AngleBetweenDeg(h.pointing->ray.direction, t.pointing_ray->direction) < 15) ++good;
      }
    }
  }
  EXPECT_GE(rays, 4);
  EXPECT_GE(good, rays - 1);
  EXPECT_GE(hits, rays - 1) << "upward rays meet the ceiling";
}

TEST(Pipeline, HeldObjectIsFoundMeasuredAndTiedToItsHand) {
  // One person 1.2..1.8 m away holding an object in a fist (objects change every segment).
  SynthParams p;
  p.frames = 12;
  p.hands_per_person = 1;
  p.objects = ObjectMode::kHeld;
  p.person_min_depth_m = 1.2;
  p.person_max_depth_m = 1.8;
  const SynthSequence seq(p, PresetCalibration(CameraPreset::kKinectV2), 5);
  PipelineConfig config;
  config.objects.enabled = true;
  Pipeline pipeline{config};
  PipelineConfig off;  // the same pipeline without the stage finds no objects
  Pipeline without{off};
  int found = 0, tied = 0, close = 0;
  for (int i = 0; i < seq.size(); ++i) {
    const SynthFrame f = seq.Render(i);
    const FrameResult r = pipeline.Process(f.frame);
    EXPECT_TRUE(without.Process(f.frame).objects.empty());
    ASSERT_EQ(f.ground_truth.objects.size(), 1u);
    const ObjectGroundTruth& truth = f.ground_truth.objects[0];
    ASSERT_GT(truth.hand_id, 0);
    EXPECT_LE(r.objects.size(), r.hands.size()) << "at most one object per hand";
    if (r.objects.empty()) continue;
    ++found;
    const ObjectResult& o = r.objects[0];
    EXPECT_TRUE(o.object.category.empty()) << "no model, no category";
    EXPECT_GT(o.object.area_px, 0);
    EXPECT_EQ(o.object.mask.size(), o.object.bbox_px.size());
    // The hand it is tied to is the true holding hand: its box (grown by 10 px) holds the true palm
    // centre. (Its palm centre itself may be off: without skin the hand mask takes part of the object.)
    for (const HandResult& h : r.hands) {
      if (h.hand.id != o.object.hand_id) continue;
      EXPECT_EQ(o.hand_track_id, h.track_id);
      const cv::Rect grown(h.hand.bbox_px.x - 10, h.hand.bbox_px.y - 10, h.hand.bbox_px.width + 20,
                           h.hand.bbox_px.height + 20);
      for (const HandGroundTruth& t : f.ground_truth.hands) {
        const cv::Point palm(static_cast<int>(t.palm_center_px.col), static_cast<int>(t.palm_center_px.row));
        if (t.id == truth.hand_id && grown.contains(palm)) ++tied;
      }
    }
    if (std::abs(o.object.distance_m - truth.distance_m) < 0.04) ++close;
    // The JSON line carries it.
    const Json j = Json::parse(FrameResultToJson(r));
    ASSERT_EQ(j["objects"].size(), r.objects.size());
    EXPECT_TRUE(j["objects"][0]["category"].is_null());
    EXPECT_NEAR(j["objects"][0]["distance_m"].get<double>(), o.object.distance_m, 1e-3);
    EXPECT_EQ(j["objects"][0]["hand_label"].get<int>(), o.object.hand_id);
  }
  EXPECT_GE(found, 9) << "a held object in most frames";
  EXPECT_GE(tied, found - 1);
  EXPECT_GE(close, found - 2) << "distance within 4 cm";
}

TEST(Pipeline, WarnsOnRepeatedAndDecreasingTimestamps) {
  const SynthSequence seq(TwoHandParams(3), PresetCalibration(CameraPreset::kKinectV2), 2);
  Pipeline pipeline{PipelineConfig{}};
  RgbdFrame f0 = seq.Render(0).frame, f1 = seq.Render(1).frame, f2 = seq.Render(2).frame;
  f1.timestamp_us = f0.timestamp_us;
  f2.timestamp_us = f0.timestamp_us - 1000;
  EXPECT_TRUE(pipeline.Process(f0).warnings.empty());
  const FrameResult r1 = pipeline.Process(f1);
  ASSERT_EQ(r1.warnings.size(), 1u);
  EXPECT_THAT(r1.warnings[0], HasSubstr("repeats"));
  const FrameResult r2 = pipeline.Process(f2);
  ASSERT_EQ(r2.warnings.size(), 1u);
  EXPECT_THAT(r2.warnings[0], HasSubstr("earlier"));
  for (const TrackState& t : r2.tracks) EXPECT_TRUE(std::isfinite(t.position_m.x));
}

TEST(Pipeline, RefusesBrokenFrames) {
  const SynthSequence seq(TwoHandParams(1), PresetCalibration(CameraPreset::kKinectV2), 2);
  const Pipeline pipeline{PipelineConfig{}};
  RgbdFrame f = seq.Render(0).frame;
  RgbdFrame small = f;
  cv::resize(f.depth, small.depth, {256, 212}, 0, 0, cv::INTER_NEAREST);
  try {
    pipeline.Analyze(small);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("256x212"));
  }
  RgbdFrame no_depth = f;
  no_depth.depth = cv::Mat();
  EXPECT_THROW(pipeline.Analyze(no_depth), InvalidArgument);
  RgbdFrame float_depth = f;
  f.depth.convertTo(float_depth.depth, CV_32F);
  EXPECT_THROW(pipeline.Analyze(float_depth), InvalidArgument);
  // A frame without colour is fine (depth-only stages), an empty depth frame gives no hands.
  RgbdFrame depth_only = f;
  depth_only.color = cv::Mat();
  EXPECT_FALSE(pipeline.Analyze(depth_only).hands.empty());
  RgbdFrame empty = f;
  empty.depth = cv::Mat::zeros(f.depth.size(), CV_16UC1);
  EXPECT_TRUE(pipeline.Analyze(empty).hands.empty());
  // Invalid configurations are refused with the key.
  PipelineConfig bad;
  bad.classification.min_confidence = 2;
  EXPECT_THROW(Pipeline{bad}, InvalidArgument);
  PipelineConfig missing_model;
  missing_model.classification.model = "/nonexistent/model.yml";
  EXPECT_THROW(Pipeline{missing_model}, IoError);
}

// ---- JSON schema and overlay -------------------------------------------------------------------

TEST(FrameResultJson, HasTheDocumentedSchema) {
  const SynthSequence seq(TwoHandParams(6), PresetCalibration(CameraPreset::kKinectV2), 7);
  Pipeline pipeline{PipelineConfig{}};
  Json j;
  for (int i = 0; i < seq.size(); ++i) j = Json::parse(FrameResultToJson(pipeline.Process(seq.Render(i).frame)));
  for (const char* key : {"frame", "timestamp_us", "people", "hands", "objects", "events", "timing_ms"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  EXPECT_EQ(j["frame"], 5);
  ASSERT_FALSE(j["hands"].empty());
  for (const Json& h : j["hands"]) {
    for (const char* key : {"id", "label", "person_id", "bbox_px", "palm_center_px", "palm_center_m", "palm_radius_m",
                            "fingertips", "finger_count", "gesture", "gesture_confidence", "pointing"}) {
      EXPECT_TRUE(h.contains(key)) << key;
    }
    EXPECT_GT(h["id"].get<int>(), 0) << "confirmed after 6 frames";
    EXPECT_EQ(h["bbox_px"].size(), 4u);
    EXPECT_EQ(h["palm_center_m"].size(), 3u);
    EXPECT_EQ(h["finger_count"].get<size_t>(), h["fingertips"].size());
    if (!h["pointing"].is_null()) {
      for (const char* key : {"origin_m", "dir", "tip_px", "color_refined", "hit_m"}) EXPECT_TRUE(h["pointing"].contains(key)) << key;
    }
  }
  ASSERT_FALSE(j["people"].empty());
  EXPECT_TRUE(j["people"][0].contains("hand_ids"));
  EXPECT_TRUE(j["people"][0].contains("distance_m"));
  EXPECT_TRUE(j["objects"].empty()) << "the objects stage is off by default";
  for (const char* key : {"people", "hands", "features", "pointing", "objects", "tracking", "total"}) {
    EXPECT_TRUE(j["timing_ms"].contains(key)) << key;
  }
}

TEST(Overlay, DrawsBesideTheDepthPanel) {
  const SynthSequence seq(TwoHandParams(1), PresetCalibration(CameraPreset::kKinectV2), 7);
  const SynthFrame f = seq.Render(0);
  Pipeline pipeline{PipelineConfig{}};
  const FrameResult r = pipeline.Process(f.frame);
  ASSERT_FALSE(r.hands.empty());
  const cv::Mat img = RenderOverlay(f.frame, r);
  EXPECT_EQ(img.type(), CV_8UC3);
  EXPECT_EQ(img.size(), cv::Size(2 * f.frame.depth.cols, f.frame.depth.rows));
  const cv::Mat twice = RenderOverlay(f.frame, r, {.scale = 2, .people = true});
  EXPECT_EQ(twice.size(), cv::Size(4 * f.frame.depth.cols, 2 * f.frame.depth.rows));
  // The palm centre is marked in red on the left panel.
  const cv::Point c(static_cast<int>(std::lround(r.hands[0].hand.palm_center_px.x)),
                    static_cast<int>(std::lround(r.hands[0].hand.palm_center_px.y)));
  const cv::Vec3b px = img.at<cv::Vec3b>(c);
  EXPECT_GT(px[2], 200);
  EXPECT_LT(px[1], 80);
  EXPECT_NE(IdColor(1), IdColor(2));
}

// ---- rgbdhand run ------------------------------------------------------------------------------

class RunCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir("run_cli");
    const auto r = test::RunCli("-q synth --out " + test::ShellQuote(*dir_ / "scene") +
                                " --frames 12 --seed 4 --hands 2 --color-size 480x270");
    ASSERT_EQ(r.code, 0) << r.out;
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string Scene() { return test::ShellQuote(*dir_ / "scene"); }
  static test::TempDir* dir_;
};
test::TempDir* RunCli::dir_ = nullptr;

TEST_F(RunCli, WritesJsonLinesOverlaysVideoAndReport) {
  const auto out = *dir_ / "run1";
  const auto r = test::RunCli("-q run " + Scene() + " --out " + test::ShellQuote(out) + " --overlays --video " +
                              test::ShellQuote(out / "overlay.avi"));
  ASSERT_EQ(r.code, 0) << r.out;
  const std::vector<Json> lines = ReadJsonLines(out / "frames.jsonl");
  ASSERT_GE(lines.size(), 12u);
  for (int i = 0; i < 12; ++i) EXPECT_EQ(lines[i]["frame"], i);
  int hands = 0;
  for (const Json& l : lines) hands += static_cast<int>(l["hands"].size());
  EXPECT_GE(hands, 18);
  EXPECT_TRUE(std::filesystem::exists(out / "overlays" / "000011.png"));
  EXPECT_GT(std::filesystem::file_size(out / "overlay.avi"), 1000u);
  for (const auto& e : std::filesystem::directory_iterator(out)) {
    EXPECT_EQ(e.path().filename().string().find(".partial-"), std::string::npos) << "temporary file left: " << e.path();
  }
  const Json summary = Json::parse(ReadAll(out / "summary.json"));
  EXPECT_EQ(summary["frames"], 12);
  EXPECT_TRUE(summary["fault"].is_null());
  EXPECT_THAT(ReadAll(out / "report.txt"), HasSubstr("mean ms per frame"));
  // The configuration used reads back.
  EXPECT_NO_THROW(LoadPipelineConfig(out / "config.yml"));
  // A second run into the same folder needs --overwrite.
  const auto again = test::RunCli("-q run " + Scene() + " --out " + test::ShellQuote(out));
  EXPECT_NE(again.code, 0);
  EXPECT_THAT(again.out, HasSubstr("--overwrite"));
}

TEST_F(RunCli, SameOutputForAnyThreadCountAndEveryN) {
  const auto a = *dir_ / "t1", b = *dir_ / "t2", c = *dir_ / "every";
  ASSERT_EQ(test::RunCli("-q run " + Scene() + " --out " + test::ShellQuote(a) + " --threads 1").code, 0);
  ASSERT_EQ(test::RunCli("-q run " + Scene() + " --out " + test::ShellQuote(b) + " --threads 2").code, 0);
  auto strip = [](std::vector<Json> lines) {
    for (Json& l : lines) l.erase("timing_ms");
    return lines;
  };
  EXPECT_EQ(strip(ReadJsonLines(a / "frames.jsonl")), strip(ReadJsonLines(b / "frames.jsonl")));
  ASSERT_EQ(test::RunCli("-q run " + Scene() + " --out " + test::ShellQuote(c) + " --every 4").code, 0);
  const auto every = ReadJsonLines(c / "frames.jsonl");
  ASSERT_GE(every.size(), 3u);
  EXPECT_EQ(every[0]["frame"], 0);
  EXPECT_EQ(every[1]["frame"], 4);
  EXPECT_EQ(every[2]["frame"], 8);
}

TEST_F(RunCli, PrintConfigAndSetAndStdout) {
  const auto r = test::RunCli("run --print-config --set segmentation.sphere.radius_m=0.125");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("radius_m: 0.125"));
  EXPECT_THAT(r.out, HasSubstr("max_coast_frames:"));
  const auto bad = test::RunCli("run --print-config --set segmentation.sphere.radius=1");
  EXPECT_EQ(bad.code, 2);
  EXPECT_THAT(bad.out, HasSubstr("segmentation.sphere.radius"));
  const auto s = test::RunCli("-q run " + Scene() + " --jsonl - --limit 2");
  ASSERT_EQ(s.code, 0) << s.out;
  std::istringstream lines(s.out);
  int n = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.empty()) continue;
    EXPECT_TRUE(Json::accept(line)) << line;
    ++n;
  }
  EXPECT_GE(n, 2);
}

TEST_F(RunCli, BadInputGivesAClearErrorAndKeepsEarlierFrames) {
  const auto missing = test::RunCli("-q run " + test::ShellQuote(*dir_ / "nope") + " --out " +
                                    test::ShellQuote(*dir_ / "o_missing"));
  EXPECT_EQ(missing.code, 3) << missing.out;
  EXPECT_FALSE(std::filesystem::exists(*dir_ / "o_missing" / "frames.jsonl"));
  EXPECT_EQ(test::RunCli("-q run").code, 2);
  EXPECT_EQ(test::RunCli("-q run " + Scene()).code, 2) << "no output named";

  // A recording whose frame 5 is corrupt: frames 0..4 are written, the exit is non-zero.
  const auto broken = *dir_ / "broken";
  std::filesystem::copy(*dir_ / "scene", broken, std::filesystem::copy_options::recursive);
  const RecordingReader reader = RecordingReader::Open(broken);
  std::ofstream(reader.entries()[5].depth_file, std::ios::binary | std::ios::trunc) << "not a png";
  const auto out = *dir_ / "o_broken";
  const auto r = test::RunCli("-q run " + test::ShellQuote(broken) + " --out " + test::ShellQuote(out));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_THAT(r.out, HasSubstr("5 frames before it"));
  const auto lines = ReadJsonLines(out / "frames.jsonl");
  ASSERT_GE(lines.size(), 5u);
  EXPECT_EQ(lines[4]["frame"], 4);
  for (const Json& l : lines) EXPECT_LT(l["frame"].get<int>(), 5);
}

// The soak check of make soak (issue 10), on a short run: samples land in summary.json, a generous
// allowance passes, a negative one is a usage error.
TEST_F(RunCli, MemoryGrowthCheck) {
  const auto out = *dir_ / "soak";
  const auto r = test::RunCli("run --synth-frames 30 --synth-seed 2 --memory --max-memory-growth 4096 --out " +
                              test::ShellQuote(out));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("memory flat"));
  const Json summary = Json::parse(ReadAll(out / "summary.json"));
  ASSERT_GE(summary["resident_mib"].size(), 2u);
  EXPECT_GT(summary["resident_mib"][0][1].get<double>(), 1.0);
  EXPECT_EQ(test::RunCli("-q run --synth-frames 3 --memory --max-memory-growth -1 --out " +
                         test::ShellQuote(*dir_ / "soak_bad"))
                .code,
            2);
}

TEST_F(RunCli, EvalTrackingScoresIds) {
  const auto r = test::RunCli("-q eval tracking " + Scene() + " --json --dropout 5 --dropout-frames 3");
  ASSERT_EQ(r.code, 0) << r.out;
  const Json j = Json::parse(r.out.substr(r.out.find('{')));
  EXPECT_EQ(j["frames"], 12);
  EXPECT_EQ(j["dropped_frames"], 3);
  EXPECT_GT(j["matched"].get<int>(), 0);
  EXPECT_EQ(j["id_switches"], 0);
}

TEST_F(RunCli, EvalSkeletonScoresARecordingAndRenderedCrowds) {
  // A recording written by `synth` (its person and hand masks are the truth).
  const auto json_path = *dir_ / "skeleton.json";
  auto r = test::RunCli("-q eval skeleton " + Scene() + " --json " + test::ShellQuote(json_path));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("people found"));
  EXPECT_THAT(r.out, HasSubstr("left_elbow"));
  Json j = Json::parse(ReadAll(json_path));
  EXPECT_EQ(j["frames_evaluated"], 12);
  EXPECT_EQ(j["people_truth"], 12);
  EXPECT_GE(j["people_found"].get<int>(), 11);
  EXPECT_LT(j["joints"]["head"]["median_m"].get<double>(), 0.05);
  EXPECT_GE(j["hands"]["right_person_rate"].get<double>(), 0.9);
  // Rendered frames with three people.
  r = test::RunCli("-q eval skeleton --frames 2 --people 3 --seed 2 --json " + test::ShellQuote(json_path));
  ASSERT_EQ(r.code, 0) << r.out;
  j = Json::parse(ReadAll(json_path));
  EXPECT_EQ(j["people_truth"], 6);
  EXPECT_EQ(j["people_found_by_count"]["3"]["truth"], 6);
  // Usage errors.
  EXPECT_EQ(test::RunCli("-q eval skeleton --frames 2 --people 7").code, 2);
  EXPECT_EQ(test::RunCli("-q eval skeleton").code, 2);
  EXPECT_EQ(test::RunCli("-q eval skeleton --frames 2 --upper-body sideways").code, 2);
}

// ---- Bags and the live Kinect path (fakenect), end to end through the unchanged CLI -----------------

std::vector<RgbdFrame> KinectV1Frames(int n) {
  SynthParams p = TwoHandParams(n);
  const SynthSequence seq(p, PresetCalibration(CameraPreset::kKinectV1), 13);
  std::vector<RgbdFrame> frames;
  for (int i = 0; i < seq.size(); ++i) frames.push_back(seq.Render(i).frame);
  return frames;
}

int HandsIn(const std::vector<Json>& lines) {
  int n = 0;
  for (const Json& l : lines) n += static_cast<int>(l["hands"].size());
  return n;
}

TEST(RunInputs, RosBagEndToEnd) {
  if (!BagSupportAvailable()) GTEST_SKIP() << "built without ROS bag support";
  test::TempDir dir("run_bag");
  const std::vector<RgbdFrame> frames = KinectV1Frames(8);
  WriteBag(dir / "scene.bag", frames, {.color_encoding = BagColorEncoding::kJpeg});
  const auto r = test::RunCli("-q run " + test::ShellQuote(dir / "scene.bag") + " --out " + test::ShellQuote(dir / "out"));
  ASSERT_EQ(r.code, 0) << r.out;
  const auto lines = ReadJsonLines(dir / "out" / "frames.jsonl");
  ASSERT_GE(lines.size(), 8u);
  EXPECT_EQ(lines[7]["frame"], 7);
  EXPECT_EQ(lines[7]["timestamp_us"], frames[7].timestamp_us);
  EXPECT_GE(HandsIn(lines), 12) << "two raised hands in most of the 8 frames";
  // A truncated bag: the frames before the cut are written, the exit is an I/O error.
  const auto size = std::filesystem::file_size(dir / "scene.bag");
  std::filesystem::resize_file(dir / "scene.bag", size * 6 / 10);
  const auto t = test::RunCli("-q run " + test::ShellQuote(dir / "scene.bag") + " --out " + test::ShellQuote(dir / "cut"));
  EXPECT_EQ(t.code, 3) << t.out;
  EXPECT_THAT(t.out, HasSubstr("frames before it were written"));
  const auto cut = ReadJsonLines(dir / "cut" / "frames.jsonl");
  EXPECT_GE(cut.size(), 2u);
  EXPECT_LT(cut.size(), 8u);
}

TEST(RunInputs, Kinect1CameraThroughFakenect) {
  constexpr const char* kFakenect = "/usr/lib/x86_64-linux-gnu/fakenect";
  if (!CameraSupportAvailable(CameraKind::kKinect1)) GTEST_SKIP() << "built without libfreenect";
  if (!std::filesystem::exists(std::filesystem::path(kFakenect) / "libfreenect.so.0.5")) {
    GTEST_SKIP() << "fakenect not installed";
  }
  test::TempDir dir("run_fakenect");
  WriteFakenectReplay(dir / "replay", KinectV1Frames(8));
  // The unchanged tool, with fakenect in place of libfreenect: it sees one Kinect replaying the scene.
  const std::string command = std::string("env LD_LIBRARY_PATH=") + kFakenect + " FAKENECT_PATH=" +
                              test::ShellQuote(dir / "replay") + " timeout 120 " + RGBDHAND_CLI_PATH +
                              " -q run --camera kinect1 --limit 8 --out " + test::ShellQuote(dir / "out") + " > " +
                              test::ShellQuote(dir / "log") + " 2>&1";
  const int rc = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  ASSERT_EQ(WEXITSTATUS(rc), 0) << ReadAll(dir / "log");
  const auto lines = ReadJsonLines(dir / "out" / "frames.jsonl");
  ASSERT_GE(lines.size(), 6u) << ReadAll(dir / "log");
  EXPECT_GE(HandsIn(lines), 10) << ReadAll(dir / "log");
  const Json summary = Json::parse(ReadAll(dir / "out" / "summary.json"));
  EXPECT_THAT(summary["source"].get<std::string>(), HasSubstr("inect"));
}

TEST(RunInputs, CameraWithoutDeviceIsAClearError) {
  if (std::getenv("FAKENECT_PATH") != nullptr) GTEST_SKIP() << "running under fakenect";
  test::TempDir dir("run_nocam");
  const auto r = test::RunCli("-q run --camera kinect1 --timeout-s 1 --out " + test::ShellQuote(dir / "o"));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_THAT(r.out, HasSubstr("Kinect"));
  EXPECT_FALSE(std::filesystem::exists(dir / "o" / "frames.jsonl"));
  const auto bad = test::RunCli("-q run --camera webcam --out " + test::ShellQuote(dir / "o"));
  EXPECT_EQ(bad.code, 2) << bad.out;
}

}  // namespace
}  // namespace rgbdhand
