// rgbdhand_fuzz_seeds OUT_DIR: writes the seed corpora of the fuzz targets, made by the project's
// own writers (WriteImage, RecordingWriter, WriteCalibration, SaveSkinModel, SaveGestureModel,
// GroundTruthToJson, PipelineConfigToYaml, WriteBag), into OUT_DIR/<target>/, and a libFuzzer
// dictionary per text format into OUT_DIR/<target>.dict. Each seed is laid out as its target's
// header comment describes (selector byte, files joined with fuzz::kSeparator).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/ml.hpp>

#include "fixtures.h"
#include "fuzz_common.h"
#include "rgbdhand/calibration_io.h"
#include "rgbdhand/camera.h"
#include "rgbdhand/error.h"
#include "rgbdhand/frame_source.h"
#include "rgbdhand/gesture_classifier.h"
#include "rgbdhand/gesture_model_io.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/pipeline_config.h"
#include "rgbdhand/recording.h"
#include "rgbdhand/rosbag_writer.h"
#include "rgbdhand/skin.h"
#include "rgbdhand/skin_io.h"
#include "rgbdhand/synth.h"

namespace fs = std::filesystem;
using rgbdhand::fuzz::Join;

namespace {

fs::path g_out;
fs::path g_scratch;
int g_count = 0;

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void Seed(const std::string& target, const std::string& name, const std::string& bytes) {
  rgbdhand::fuzz::WriteBytes(g_out / target / name, bytes);
  ++g_count;
}

std::string Byte(int b) { return std::string(1, static_cast<char>(b)); }

/// The bytes WriteImage produces for `image` under `name` (the extension picks the format).
std::string ImageBytes(const cv::Mat& image, const std::string& name) {
  const fs::path p = g_scratch / name;
  rgbdhand::WriteImage(p, image);
  return ReadAll(p);
}

void Dictionary(const std::string& target, const std::vector<std::string>& words) {
  std::ofstream out(g_out / (target + ".dict"), std::ios::binary);
  for (const std::string& w : words) {
    out << '"';
    for (unsigned char ch : w) {
      if (ch == '"' || ch == '\\' || ch < 0x20 || ch >= 0x7f) {
        char buf[8];
        std::snprintf(buf, sizeof buf, "\\x%02X", ch);
        out << buf;
      } else {
        out << ch;
      }
    }
    out << "\"\n";
  }
}

rgbdhand::RgbdCalibration FixtureCalibration(double unit_m = 0.001) {
  const cv::Size size(rgbdhand::fuzz::kFixtureCols, rgbdhand::fuzz::kFixtureRows);
  rgbdhand::RgbdCalibration c = rgbdhand::GenericCalibration(size, size, unit_m);
  c.name = "fuzz_fixture";
  return c;
}

std::vector<rgbdhand::RgbdFrame> FixtureFrames(int n) {
  std::vector<rgbdhand::RgbdFrame> frames;
  for (int i = 0; i < n; ++i) {
    rgbdhand::RgbdFrame f;
    f.depth = rgbdhand::fuzz::FixtureDepth(i);
    f.color = rgbdhand::fuzz::FixtureColor(i);
    f.calibration = FixtureCalibration();
    f.depth_unit_m = f.calibration.depth_unit_m;
    f.timestamp_us = 1'000'000 + i * 33'333;
    f.color_timestamp_us = f.timestamp_us + 1'000;
    f.index = i;
    frames.push_back(f);
  }
  return frames;
}

/// Ground-truth lines of a short synthetic sequence (people, raised hands, fingertips).
std::vector<std::string> SynthGroundTruth() {
  std::vector<std::string> lines;
  rgbdhand::SynthParams params;
  params.frames = 3;
  params.noise = rgbdhand::NoDepthNoise();
  params.clutter_objects = 0;
  params.people = 2;
  params.hands_per_person = 2;
  params.gestures = {rgbdhand::Gesture::kPoint, rgbdhand::Gesture::kV};
  rgbdhand::RgbdCalibration cal = rgbdhand::PresetCalibration(rgbdhand::CameraPreset::kKinectV2);
  cal.depth = rgbdhand::ScaleIntrinsics(cal.depth, {128, 106});
  cal.color = rgbdhand::ScaleIntrinsics(cal.color, {192, 108});
  const rgbdhand::SynthSequence seq(params, cal, 7);
  for (int i = 0; i < seq.size(); ++i) {
    rgbdhand::FrameGroundTruth gt = seq.Render(i).ground_truth;
    gt.hand_mask = "hand_masks/" + std::to_string(i) + ".png";
    lines.push_back(rgbdhand::GroundTruthToJson(gt));
  }
  return lines;
}

// ---- Per target ---------------------------------------------------------------------------------

void ImageSeeds() {
  // Selector: bits 0-1 reader (0 depth, 1 colour, 2 both), bits 2-4 extension (see fuzz_image.cpp).
  const cv::Mat depth = rgbdhand::fuzz::FixtureDepth(0);
  const cv::Mat color = rgbdhand::fuzz::FixtureColor(0);
  Seed("fuzz_image", "depth_png", Byte(0 | 0 << 2) + ImageBytes(depth, "d.png"));
  Seed("fuzz_image", "depth_tiff", Byte(0 | 1 << 2) + ImageBytes(depth, "d.tiff"));
  Seed("fuzz_image", "depth_pgm", Byte(0 | 2 << 2) + ImageBytes(depth, "d.pgm"));
  Seed("fuzz_image", "color_png", Byte(1 | 0 << 2) + ImageBytes(color, "c.png"));
  Seed("fuzz_image", "color_ppm", Byte(1 | 3 << 2) + ImageBytes(color, "c.ppm"));
  Seed("fuzz_image", "color_jpg", Byte(1 | 4 << 2) + ImageBytes(color, "c.jpg"));
  Seed("fuzz_image", "color_bmp", Byte(1 | 5 << 2) + ImageBytes(color, "c.bmp"));
  Seed("fuzz_image", "grey_png_both", Byte(2) + ImageBytes(cv::Mat(6, 8, CV_8UC1, cv::Scalar(9)), "g.png"));
  cv::Mat bgra(6, 8, CV_8UC4, cv::Scalar(1, 2, 3, 4));
  Seed("fuzz_image", "bgra_png_both", Byte(2) + ImageBytes(bgra, "a.png"));
}

void TumSeeds(const std::vector<std::string>& gt_lines) {
  // A recording written by RecordingWriter; its frame files are named like the fixtures.
  const fs::path rec = g_scratch / "recording";
  {
    rgbdhand::RecordingWriter writer(rec, FixtureCalibration());
    const std::vector<rgbdhand::RgbdFrame> frames = FixtureFrames(2);
    for (size_t i = 0; i < frames.size(); ++i) writer.Write(frames[i], gt_lines[i % gt_lines.size()]);
    writer.Close();
  }
  const std::string depth_txt = ReadAll(rec / "depth.txt");
  const std::string rgb_txt = ReadAll(rec / "rgb.txt");
  const std::string calib = ReadAll(rec / "calibration.yml");
  const std::string gt = ReadAll(rec / "groundtruth.jsonl");
  // Flags: bit 0 rgb.txt, bit 1 calibration.yml, bit 2 groundtruth.jsonl, bit 3 calibration as
  // --calibration, bit 4 zero drift.
  Seed("fuzz_tum_recording", "full", Byte(7) + Join({depth_txt, rgb_txt, calib, gt}));
  Seed("fuzz_tum_recording", "depth_only", Byte(2) + Join({depth_txt, calib}));
  Seed("fuzz_tum_recording", "option_calibration", Byte(1 | 2 | 8) + Join({depth_txt, rgb_txt, calib}));
  Seed("fuzz_tum_recording", "no_calibration_rgb", Byte(1 | 16) + Join({depth_txt, rgb_txt}));
  // TUM benchmark style: comments, 5000 units per metre, a preset resolution, missing files.
  Seed("fuzz_tum_recording", "tum_vga",
       Byte(0) + "# depth maps\n# file: 'rgbd_dataset_freiburg1_xyz.bag'\n# timestamp filename\n"
                 "1305031102.160407 depth/vga.png\n1305031102.194330 depth/vga.png\n");
  Seed("fuzz_tum_recording", "tum_mixed",
       Byte(1) + Join({"1.0 depth/000000.png\n2.5 depth/small.png\n3 depth/grey8.png\n",
                       "0.99 rgb/000000.png\n2.49 rgb/small.png\n3.0 rgb/depth16.png\n"}));
  Seed("fuzz_tum_recording", "missing", Byte(0) + "0.000001 depth/000000.png\n0.000002 depth/nothere.png\n");
  rgbdhand::fuzz::Remove(rec);
}

void PairSeeds() {
  // Flags: bits 0-1 layout, bit 2 extra valid pair, bit 3 unpaired depth, bit 4 calibration.yml,
  // bits 5-6 extension (see fuzz_pair_recording.cpp).
  const std::string depth = ImageBytes(rgbdhand::fuzz::FixtureDepth(0), "pd.png");
  const std::string color = ImageBytes(rgbdhand::fuzz::FixtureColor(0), "pc.png");
  rgbdhand::WriteCalibration(g_scratch / "pair_cal.yml", FixtureCalibration());
  const std::string calib = ReadAll(g_scratch / "pair_cal.yml");
  Seed("fuzz_pair_recording", "subfolders", Byte(0) + Join({depth, color}));
  Seed("fuzz_pair_recording", "rgb_subfolder_extra", Byte(1 | 4 | 8) + Join({depth, color}));
  Seed("fuzz_pair_recording", "suffixes_calibration", Byte(2 | 16) + Join({depth, color, calib}));
  Seed("fuzz_pair_recording", "single_pair", Byte(3 | 16) + Join({depth, color, calib}));
  Seed("fuzz_pair_recording", "depth_only", Byte(0 | 4) + depth);
  Seed("fuzz_pair_recording", "tiff", Byte(0 | 1 << 5) +
                                          Join({ImageBytes(rgbdhand::fuzz::FixtureDepth(1), "pd.tiff"), color}));
  Seed("fuzz_pair_recording", "vga_preset",
       Byte(2) + Join({ImageBytes(rgbdhand::fuzz::FixtureDepth(0, 640, 480), "vga.png"),
                       ImageBytes(rgbdhand::fuzz::FixtureColor(0, 640, 480), "vgac.jpg")}));
}

void CalibrationSeeds() {
  int i = 0;
  for (const std::string& name : rgbdhand::CameraPresetNames()) {
    const fs::path p = g_scratch / ("cal" + std::to_string(i++) + ".yml");
    rgbdhand::WriteCalibration(p, rgbdhand::PresetCalibration(*rgbdhand::CameraPresetFromString(name)));
    Seed("fuzz_calibration", name, ReadAll(p));
  }
  rgbdhand::RgbdCalibration distorted = FixtureCalibration();
  distorted.depth.distortion = {0.1, -0.05, 0.001, 0.002, 0.01};
  distorted.depth_to_color.translation_m = {-0.052, 0.001, 0.002};
  const double a = 0.1;
  distorted.depth_to_color.rotation = {std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1};
  rgbdhand::WriteCalibration(g_scratch / "cal_d.yml", distorted);
  Seed("fuzz_calibration", "distorted", ReadAll(g_scratch / "cal_d.yml"));
  Seed("fuzz_calibration", "no_directive", rgbdhand::CalibrationToYaml(FixtureCalibration()).substr(14));
  Dictionary("fuzz_calibration",
             {"%YAML:1.0", "---", "name", "depth_unit_m", "depth", "color", "width", "height", "fx", "fy", "cx", "cy",
              "distortion", "depth_to_color", "rotation", "translation_m", ": ", "[ ", " ]", ", ", "\n   ", "1.0e-03",
              "!!opencv-matrix", "rows", "cols", "dt", "data", "{", "}", "-", ".inf", ".nan", "1e308", "-0."});
}

void ManifestSeeds() {
  // Selector bit 0: 0 skin, 1 gesture. Fixture files: color.png mask.png mask_big.png depth.png
  // depth8.png crop.png (see fuzz_manifest.cpp).
  Seed("fuzz_manifest", "skin", Byte(0) + "id,image,mask\na,color.png,mask.png\nb,color.png,mask_big.png\n");
  Seed("fuzz_manifest", "skin_crlf", Byte(0) + "id,image,mask\r\n1,color.png,mask.png\r\n,color.png,nothere.png\r\n");
  Seed("fuzz_manifest", "gesture",
       Byte(1) + "id,subject,label,color,depth,hand_crop,depth_unit_m\n"
                 "s1,p1,open,color.png,depth.png,crop.png,0.001\n"
                 "s2,p1,fist,,depth8.png,,relative\n"
                 "s3,p2,point,color.png,,crop.png,\n");
  Seed("fuzz_manifest", "gesture_reordered",
       Byte(1) + "depth_unit_m,hand_crop,depth,color,label,subject,id,extra\n"
                 "1e-3,crop.png,depth.png,color.png,v,p9,x1,\n");
  Dictionary("fuzz_manifest", {"id", "image", "mask", "subject", "label", "color", "depth", "hand_crop",
                               "depth_unit_m", "relative", ",", "\r\n", "color.png", "mask.png", "mask_big.png",
                               "depth.png", "depth8.png", "crop.png", "../", "0.001"});
}

void GroundTruthSeeds(const std::vector<std::string>& gt_lines) {
  for (size_t i = 0; i < gt_lines.size(); ++i) Seed("fuzz_ground_truth", "synth" + std::to_string(i), gt_lines[i]);
  Seed("fuzz_ground_truth", "empty_frame", rgbdhand::GroundTruthToJson(rgbdhand::FrameGroundTruth{}));
  Dictionary("fuzz_ground_truth",
             {"frame", "timestamp_us", "color_timestamp_us", "hand_mask", "hand_mask_color", "person_mask",
              "person_mask_color", "people", "id", "skin_tone", "hands", "person_id", "side", "left", "right",
              "gesture", "in_transition", "extended_fingers", "palm_center", "position_m", "pixel", "row", "col",
              "fingertips", "finger", "tip_m", "extended", "visible", "pointing_ray", "origin_m", "direction",
              "mask_area_px", "thumb", "index", "middle", "ring", "little", "point", "open", "fist", "true", "false",
              "null", "1e400", "-1e400", "9223372036854775807", "-9223372036854775808", "2147483648", "\\u0000"});
}

rgbdhand::SkinTrainingImage SkinExample(int seed) {
  cv::RNG rng(static_cast<uint64_t>(seed) + 3);
  rgbdhand::SkinTrainingImage ex;
  ex.bgr.create(24, 32, CV_8UC3);
  ex.mask = cv::Mat::zeros(24, 32, CV_8UC1);
  for (int r = 0; r < 24; ++r) {
    for (int c = 0; c < 32; ++c) {
      const bool skin = (r - 12) * (r - 12) + (c - 16) * (c - 16) < 40;
      ex.mask.at<uint8_t>(r, c) = skin ? 255 : 0;
      ex.bgr.at<cv::Vec3b>(r, c) = skin ? cv::Vec3b(uint8_t(rng.uniform(90, 130)), uint8_t(rng.uniform(130, 170)), uint8_t(rng.uniform(190, 235)))
                                        : cv::Vec3b(uint8_t(rng.uniform(120, 250)), uint8_t(rng.uniform(60, 200)), uint8_t(rng.uniform(0, 60)));
    }
  }
  return ex;
}

std::string SvmYaml() {
  cv::Ptr<cv::ml::SVM> svm = cv::ml::SVM::create();
  svm->setType(cv::ml::SVM::C_SVC);
  svm->setKernel(cv::ml::SVM::RBF);
  svm->setC(10);
  svm->setGamma(0.5);
  cv::Mat x(12, 6, CV_32F), y(12, 1, CV_32S);
  cv::RNG rng(5);
  for (int i = 0; i < 12; ++i) {
    y.at<int>(i) = i % 3;
    for (int j = 0; j < 6; ++j) x.at<float>(i, j) = static_cast<float>(rng.uniform(0.0, 1.0) + (i % 3) * (j % 2));
  }
  svm->train(x, cv::ml::ROW_SAMPLE, y);
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "opencv_ml_svm" << "{";
  svm->write(fs);
  fs << "}";
  return fs.releaseAndGetString();
}

void ModelSeeds() {
  // Selector: bit 0 gesture (else skin), bit 1 extension .json (else .yml).
  std::vector<std::vector<rgbdhand::SkinTrainingImage>> sets(2);
  for (int i = 0; i < 4; ++i) sets[i % 2].push_back(SkinExample(i));
  rgbdhand::SkinTrainParams hist;
  hist.method = rgbdhand::SkinMethod::kHistogram;
  hist.bins = 4;
  rgbdhand::SaveSkinModel(g_scratch / "skin_hist.yml", rgbdhand::TrainSkinModel(sets, hist));
  Seed("fuzz_model", "skin_histogram", Byte(0) + ReadAll(g_scratch / "skin_hist.yml"));
  rgbdhand::SkinTrainParams forest;
  forest.method = rgbdhand::SkinMethod::kForest;
  forest.bins = 2;
  forest.samples_per_set = 200;
  forest.trees = 2;
  forest.max_depth = 3;
  forest.work_max_side = 32;
  rgbdhand::SaveSkinModel(g_scratch / "skin_forest.yml", rgbdhand::TrainSkinModel(sets, forest));
  Seed("fuzz_model", "skin_forest", Byte(0) + ReadAll(g_scratch / "skin_forest.yml"));
  (void)rgbdhand::LoadSkinModel(g_scratch / "skin_hist.yml");  // the seeds must load
  (void)rgbdhand::LoadSkinModel(g_scratch / "skin_forest.yml");

  rgbdhand::GestureModel femd;
  femd.params.kind = rgbdhand::GestureClassifierKind::kFemd;
  femd.labels = {"fist", "open", "point"};
  femd.templates = {{0, {}}, {1, {{-60, -40, 0.1}, {-20, 0, 0.1}, {20, 40, 0.12}}}, {2, {{-10, 10, 0.15}}}};
  rgbdhand::GestureModel tree;
  tree.params.kind = rgbdhand::GestureClassifierKind::kTree;
  tree.labels = {"fist", "open"};
  tree.tree_alpha = 0.01;
  tree.tree = {{3, 0.5, 1, 2, 0, {4, 4}}, {-1, 0, -1, -1, 0, {4, 0}}, {-1, 0, -1, -1, 1, {0, 4}}};
  rgbdhand::GestureModel svm;
  svm.params.kind = rgbdhand::GestureClassifierKind::kSvm;
  svm.labels = {"fist", "open", "point"};
  svm.svm_yaml = SvmYaml();
  svm.feature_mean.assign(6, 0.5f);
  svm.feature_scale.assign(6, 2.0f);
  for (const auto& [name, model] : {std::pair{"femd", femd}, std::pair{"tree", tree}, std::pair{"svm", svm}}) {
    for (const char* ext : {".yml", ".json"}) {
      const fs::path p = g_scratch / (std::string("gesture_") + name + ext);
      rgbdhand::SaveGestureModel(p, model);
      (void)rgbdhand::GestureClassifier(rgbdhand::LoadGestureModel(p));  // the seed must load
      Seed("fuzz_model", std::string("gesture_") + name + ext, Byte(std::string(ext) == ".json" ? 3 : 1) + ReadAll(p));
    }
  }
  Dictionary("fuzz_model",
             {"%YAML:1.0", "kind", "rgbdhand-skin-model", "version", "method", "histogram", "forest", "bins", "theta",
              "work_max_side", "skin_prob", "nonskin_prob", "!!opencv-matrix", "rows", "cols", "dt", "data", "format",
              "rgbdhand-gesture-model", "classifier", "femd", "tree", "svm", "labels", "params", "seed",
              "template_labels", "clusters", "tree_nodes", "tree_alpha", "feature_mean", "feature_scale",
              "opencv_ml_svm", "sv_total", "support_vectors", "decision_functions", "var_count", "class_count",
              "class_labels", "alpha", "index", "rho", "ntrees", "trees", "nodes", "splits", "var", "quality",
              "le", "depth", "value", "norm_class_idx", "nodes", "\"$base64$", "1e400", "-1", "2147483647"});
}

void PipelineSeeds() {
  const rgbdhand::PipelineConfig defaults;
  Seed("fuzz_pipeline_config", "defaults", rgbdhand::PipelineConfigToYaml(defaults));
  rgbdhand::PipelineConfig changed;
  changed.skin.enabled = true;
  changed.registration.enabled = true;
  changed.hole_filling.enabled = true;
  changed.pointing.plane = rgbdhand::PlaneMode::kGiven;
  changed.tracking.enabled = false;
  Seed("fuzz_pipeline_config", "changed", rgbdhand::PipelineConfigToYaml(changed));
  Seed("fuzz_pipeline_config", "partial", "skin:\n  enabled: true\n  params:\n    method: ycbcr\ntracking: {enabled: false}\n");
  Seed("fuzz_pipeline_config", "empty", "");
  std::vector<std::string> words = {"enabled", "true", "false", "params", "method", ": ", "{", "}", "[", "]", "\n  ",
                                    "- ", "~", "null", ".nan", ".inf", "-.inf", "1e400", "&a", "*a", "<<", "!!str"};
  for (const std::string& key : rgbdhand::PipelineConfigKeys()) {
    std::stringstream ss(key);
    for (std::string part; std::getline(ss, part, '.');) words.push_back(part);
  }
  std::sort(words.begin(), words.end());
  words.erase(std::unique(words.begin(), words.end()), words.end());
  Dictionary("fuzz_pipeline_config", words);
}

void BagSeeds() {
  if (!rgbdhand::BagSupportAvailable()) return;
  const std::vector<rgbdhand::RgbdFrame> frames = FixtureFrames(2);
  struct Variant {
    const char* name;
    rgbdhand::BagWriterOptions options;
  };
  std::vector<Variant> variants;
  variants.push_back({"plain", {}});
  rgbdhand::BagWriterOptions o;
  o.depth_encoding = rgbdhand::BagDepthEncoding::k32FC1;
  o.color_encoding = rgbdhand::BagColorEncoding::kRgb8;
  variants.push_back({"float_rgb8", o});
  o = {};
  o.color_encoding = rgbdhand::BagColorEncoding::kJpeg;
  o.lz4 = true;
  variants.push_back({"jpeg_lz4", o});
  o = {};
  o.color_encoding = rgbdhand::BagColorEncoding::kPng;
  o.depth_info_topic.clear();
  variants.push_back({"png_no_info", o});
  o = {};
  o.color_topic.clear();
  variants.push_back({"depth_only", o});
  for (const Variant& v : variants) {
    const fs::path p = g_scratch / (std::string(v.name) + ".bag");
    rgbdhand::WriteBag(p, frames, v.options);
    Seed("fuzz_rosbag", v.name, ReadAll(p));
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: rgbdhand_fuzz_seeds OUT_DIR\n"
                 "writes OUT_DIR/<target>/ seed files and OUT_DIR/<target>.dict dictionaries\n";
    return 2;
  }
  try {
    g_out = argv[1];
    g_scratch = g_out / ".scratch";
    rgbdhand::fuzz::Remove(g_scratch);
    fs::create_directories(g_scratch);
    const std::vector<std::string> gt = SynthGroundTruth();
    ImageSeeds();
    TumSeeds(gt);
    PairSeeds();
    CalibrationSeeds();
    ManifestSeeds();
    GroundTruthSeeds(gt);
    ModelSeeds();
    PipelineSeeds();
    BagSeeds();
    rgbdhand::fuzz::Remove(g_scratch);
    std::cout << "rgbdhand_fuzz_seeds: wrote " << g_count << " seeds into " << g_out.string() << "\n";
  } catch (const std::exception& e) {
    std::cerr << "rgbdhand_fuzz_seeds: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
