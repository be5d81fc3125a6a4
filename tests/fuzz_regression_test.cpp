// Regression tests for the findings of the libFuzzer targets in fuzz/ (issue 10). Each test is
// named after its finding, embeds the (minimised) input that triggered it, and checks that the
// reader now refuses it with a clear rgbdhand::IoError / InvalidArgument naming the problem.
// The raw inputs are also kept in fuzz/regressions/<target>/, which fuzz/run.sh adds to the corpora.

#include <fstream>
#include <map>
#include <string>
#include <string_view>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "rgbdhand/calibration_io.h"
#include "rgbdhand/camera.h"
#include "rgbdhand/error.h"
#include "rgbdhand/frame_source.h"
#include "rgbdhand/gesture_model_io.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/pipeline_config.h"
#include "rgbdhand/rosbag_writer.h"
#include "rgbdhand/skin_io.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

/// Writes the bytes of a fuzzer input to `dir/name` and returns the path.
fs::path WriteInput(const test::TempDir& dir, const std::string& name, std::string_view bytes) {
  const fs::path path = dir / name;
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

/// Runs `read` and expects an exception of type E whose message contains every one of `parts`.
template <class E, class F>
void ExpectError(F read, std::initializer_list<const char*> parts) {
  try {
    read();
    FAIL() << "no exception";
  } catch (const E& e) {
    for (const char* part : parts) EXPECT_THAT(e.what(), HasSubstr(part));
  }
}

// fuzz_calibration: OpenCV's YAML parser throws std::length_error on this text, which escaped
// ReadCalibration as a non-rgbdhand exception.
TEST(FuzzRegression, CalibrationYamlLengthError) {
  test::TempDir dir;
  const fs::path path = WriteInput(dir, "calibration.yml", "o:h:]\n  :");
  ExpectError<IoError>([&] { ReadCalibration(path); }, {"calibration.yml", "not valid YAML"});
}

// fuzz_model: a skin model whose table says cols: 0 but holds 64 values made cv::read throw a
// cv::Exception (nelems == m.total()*m.channels()) out of LoadSkinModel.
TEST(FuzzRegression, SkinModelMatrixDataSize) {
  test::TempDir dir;
  std::string values;
  for (int i = 0; i < 64; ++i) values += (i ? ", " : "") + std::string("0.");
  const std::string text = "%YAML:1.0\n---\nkind: rgbdhand-skin-model\nversion: 1\nmethod: histogram\nbins: 4\n"
                           "theta: 1.\nwork_max_side: 320\n"
                           "skin_prob: !!opencv-matrix\n   rows: 64\n   cols: 1\n   dt: f\n   data: [ " + values + " ]\n"
                           "nonskin_prob: !!opencv-matrix\n   rows: 64\n   cols: 0\n   dt: f\n   data: [ " + values + " ]\n";
  const fs::path path = WriteInput(dir, "skin.yml", text);
  ExpectError<IoError>([&] { LoadSkinModel(path); }, {"skin.yml", "malformed"});
}

// fuzz_model: a "!!binary" block with a non-base64 byte in it made OpenCV 4.6's base64 decoder
// (cv::FileStorage::Impl::parseBase64) loop forever (libFuzzer timeout in LoadGestureModel).
TEST(FuzzRegression, GestureModelBase64InvalidCharHang) {
  test::TempDir dir;
  const std::string text =
      "%YAML:1.0\n---\nm:\n   v:\n      - !!binary |\n"
      "         ZiAgICAgICAgICAgICAgICAgICAgICAgzJ1wOnvQ6T8H6uc+hxynP4OjaT+EDL4/\n"
      "      - !!binary |\n"
      "        \xff\xff ZiAgICAgICAgICAgICAgICAgICAgIC            aSAgICAgICAgICAgICAgICAgICAgICAgAQAAAAQAAAAHAAAAA=\n";
  const fs::path path = WriteInput(dir, "model.yml", text);
  ExpectError<IoError>([&] { LoadGestureModel(path); }, {"model.yml", "line 5", "base64"});
  ExpectError<IoError>([&] { LoadSkinModel(path); }, {"model.yml", "line 5", "base64"});
}

// fuzz_model: a !!binary block of valid base64 characters whose header disagrees with its data
// hung OpenCV's base64 decoder too, so no base64 block is read at all (rgbdhand writes none).
TEST(FuzzRegression, GestureModelBase64DecoderHangValidChars) {
  test::TempDir dir;
  const std::string text =
      "%YAML:1.0\n---\nformat: rgbdhand-gesture-model\nversion: 1\nm: !!binary |\n   ZiAgICAgICAgICAgICAgICAgICAg\n";
  const fs::path path = WriteInput(dir, "model.yml", text);
  ExpectError<IoError>([&] { LoadGestureModel(path); }, {"model.yml", "line 5", "base64"});
  const fs::path json = WriteInput(dir, "model.json", "{\"m\": \"$base64$ZiAg\"}");
  ExpectError<IoError>([&] { LoadGestureModel(json); }, {"model.json", "base64"});
}

// fuzz_calibration: 96 bytes of malformed YAML (a sequence entry after a map, a second key on the
// same line) sent cv::FileStorage into an endless loop. The text is now parsed by yaml-cpp first.
TEST(FuzzRegression, CalibrationYamlParserHang) {
  test::TempDir dir;
  const std::string text =
      "%YAML:1.0\n   x: 7.5000000000000000e+00\n-to-colour extrinsics\nname: fuzz_fixfxn_m: [ 0., 0., 0. ]";
  const fs::path path = WriteInput(dir, "calibration.yml", text);
  ExpectError<IoError>([&] { ReadCalibration(path); }, {"calibration.yml", "line 2", "indentation"});
  ExpectError<IoError>([&] { LoadSkinModel(path); }, {"calibration.yml", "line 2", "indentation"});
}

// fuzz_pair_recording: a calibration whose "cx:" value continued on the next line as a plain
// scalar ("-to-colour extrinsics") is valid YAML, but cv::FileStorage looped on it. Only the shapes
// cv::FileStorage writes are handed to it now (file_storage_check.h).
TEST(FuzzRegression, CalibrationPlainScalarContinuationHang) {
  test::TempDir dir;
  const fs::path path = WriteInput(dir, "calibration.yml",
                                   "%YAML:1.0\n---\ndepth:\n   cx: 7.5\n-to-colour extrinsics\nname: x\n");
  ExpectError<IoError>([&] { ReadCalibration(path); }, {"calibration.yml", "line 5", "expected 'key: value'"});
}

// fuzz_calibration, fuzz_model, fuzz_tum_recording: two bytes, ",\xC0", sent yaml-cpp 0.7 into an
// endless loop (invalid UTF-8). Every YAML text is checked to be UTF-8 first, the pipeline
// configuration too.
TEST(FuzzRegression, YamlCppInvalidUtf8Hang) {
  test::TempDir dir;
  const fs::path path = WriteInput(dir, "calibration.yml", ",\xC0");
  ExpectError<IoError>([&] { ReadCalibration(path); }, {"calibration.yml", "line 1", "not valid UTF-8"});
  ExpectError<IoError>([&] { LoadGestureModel(path); }, {"calibration.yml", "not valid UTF-8"});
  PipelineConfig config;
  ExpectError<InvalidArgument>([&] { ApplyPipelineYaml(config, ",\xC0", "cfg.yml"); }, {"cfg.yml", "UTF-8"});
  // Text that is UTF-8 (a degree sign, an accent) still reads.
  EXPECT_NO_THROW(ApplyPipelineYaml(config, "# 30\xC2\xB0 caf\xC3\xA9\n", "cfg.yml"));
}

// fuzz_model: a matrix header claiming more elements than the file has characters made OpenCV
// allocate 64 GiB before reading the data. Sizes and counts are bounded by the file's length now.
TEST(FuzzRegression, ModelMatrixRowsBeyondFileSize) {
  test::TempDir dir;
  const fs::path path = WriteInput(dir, "model.yml",
                                   "%YAML:1.0\n---\nkind: rgbdhand-skin-model\nm: !!opencv-matrix\n   rows: 4000000000\n"
                                   "   cols: 16\n   dt: d\n   data: [ 0. ]\n");
  ExpectError<IoError>([&] { LoadSkinModel(path); }, {"model.yml", "line 5", "'rows' is 4000000000"});
  const fs::path slash = WriteInput(dir, "slash.yml", "%YAML:1.0\n---\nm: !!opencv-matrix\n   rows: 4\n   cols: /5\n");
  ExpectError<IoError>([&] { LoadGestureModel(slash); }, {"slash.yml", "line 5", "'cols' must be a whole number"});
  const fs::path json = WriteInput(dir, "model.json", R"({"m": {"type_id": "opencv-matrix", "rows": 99999999, "cols": 1}})");
  ExpectError<IoError>([&] { LoadGestureModel(json); }, {"model.json", "'rows'"});
}

// Deeply nested flow collections are refused before any parser recurses into them.
TEST(FuzzRegression, YamlNestingIsBounded) {
  test::TempDir dir;
  const fs::path path = WriteInput(dir, "calibration.yml", "a: " + std::string(100000, '[') + "\n");
  ExpectError<IoError>([&] { ReadCalibration(path); }, {"calibration.yml", "line 1", "nested deeper than 64"});
  PipelineConfig config;
  ExpectError<InvalidArgument>([&] { ApplyPipelineYaml(config, "a: " + std::string(100000, '{'), "cfg.yml"); },
                               {"cfg.yml", "nested deeper"});
}

// fuzz_ground_truth: "timestamp_us": 3.5e23 (a float where an integer belongs) was cast to int64_t
// by nlohmann-json, undefined behaviour (UBSan in from_json.hpp). Now refused, naming the field.
TEST(FuzzRegression, GroundTruthTimestampFloatOutOfRange) {
  std::string line = GroundTruthToJson(FrameGroundTruth{});
  const std::string key = "\"timestamp_us\":0";
  ASSERT_NE(line.find(key), std::string::npos);
  line.replace(line.find(key), key.size(), "\"timestamp_us\":3.49544e+23");
  ExpectError<InvalidArgument>([&] { GroundTruthFromJson(line); }, {"frame.timestamp_us", "whole number"});
  // A float that is a whole number is refused too (ground truth writes integers), as is an int
  // field beyond int's range.
  line = GroundTruthToJson(FrameGroundTruth{});
  line.replace(line.find("\"frame\":0"), 9, "\"frame\":4294967296");
  ExpectError<InvalidArgument>([&] { GroundTruthFromJson(line); }, {"frame.frame", "whole number"});
}

// fuzz_model: a model file whose top level is a sequence, not a map, made cv::FileNode::operator[]
// throw a cv::Exception (isMap() assertion) out of LoadGestureModel.
TEST(FuzzRegression, GestureModelRootNotAMap) {
  test::TempDir dir;
  const fs::path path = WriteInput(dir, "model.yml", "%YAML:1.0\n---\n- 1\n- 2\n");
  ExpectError<IoError>([&] { LoadGestureModel(path); }, {"model.yml", "not a map"});
  ExpectError<IoError>([&] { LoadSkinModel(path); }, {"model.yml"});
}

// fuzz_calibration: a width of 1e10 (or .inf) was cast from double to int, undefined behaviour
// (UBSan: "1e+10 is outside the range of representable values of type 'int'") in ReadIntrinsics.
TEST(FuzzRegression, CalibrationWidthNotAnInt) {
  test::TempDir dir;
  const fs::path path = WriteInput(dir, "calibration.yml", "depth_unit_m: 0.001\ndepth:\n   width: 1e10\n");
  ExpectError<IoError>([&] { ReadCalibration(path); }, {"calibration.yml", "width"});
}

std::string ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// A two-frame bag written by WriteBag (16x12 depth and colour).
std::string SmallBag(const test::TempDir& dir) {
  std::vector<RgbdFrame> frames(2);
  for (int i = 0; i < 2; ++i) {
    RgbdFrame& f = frames[i];
    f.calibration = GenericCalibration({16, 12}, {16, 12}, 0.001);
    f.depth = cv::Mat(12, 16, CV_16UC1, cv::Scalar(900 + i));
    f.color = cv::Mat(12, 16, CV_8UC3, cv::Scalar(10, 20, 30));
    f.timestamp_us = f.color_timestamp_us = 1000000 + 33333 * i;
    f.index = i;
  }
  WriteBag(dir / "good.bag", frames);
  return ReadBytes(dir / "good.bag");
}

uint32_t Le32At(const std::string& b, size_t at) {
  return uint32_t(uint8_t(b[at])) | uint32_t(uint8_t(b[at + 1])) << 8 | uint32_t(uint8_t(b[at + 2])) << 16 |
         uint32_t(uint8_t(b[at + 3])) << 24;
}

void SetLe32(std::string& b, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = char((v >> (8 * i)) & 0xff);
}

/// Opens a bag and reads it to the end: (frames read, whether a warning contained `warning`).
std::pair<int, bool> ReadWholeBag(const fs::path& path, const std::string& warning) {
  auto source = OpenBagSource(path);
  bool warned = false;
  for (const std::string& w : source->TakeWarnings()) warned = warned || w.find(warning) != std::string::npos;
  int frames = 0;
  while (source->Next()) ++frames;
  return {frames, warned};
}

/// Byte offset of the first entry of the first index data record of a bag WriteBag wrote. The
/// record's header is conn, count, op=\x04, ver (rosbag writes the fields sorted), 47 bytes; its
/// data are entries of time (8 bytes: seconds, nanoseconds) + offset (4).
size_t FirstIndexEntry(const std::string& bag) {
  const size_t op = bag.find(std::string("op=\x04", 4));
  EXPECT_NE(op, std::string::npos);
  const size_t header_start = op - 4 - (4 + 9) - (4 + 10) - 4;
  EXPECT_EQ(Le32At(bag, header_start), 47u);
  EXPECT_EQ(Le32At(bag, header_start + 4 + 47) % 12, 0u);
  return header_start + 4 + 47 + 4;
}

// The structure check must accept what WriteBag writes: rosbag opens it, no salvage warning.
TEST(FuzzRegression, RosbagCheckAcceptsWrittenBags) {
  test::TempDir dir;
  SmallBag(dir);
  const auto [frames, warned] = ReadWholeBag(dir / "good.bag", "cannot open");
  EXPECT_FALSE(warned);
  EXPECT_EQ(frames, 2);
}

// fuzz_rosbag: a header field whose length runs past its record made ros::Header::parse (inside
// rosbag::Bag::open) read past its buffer (ASan heap-buffer-overflow in Bag::readFileHeaderRecord).
// The bag is now checked first and, being damaged at its first record, refused.
TEST(FuzzRegression, RosbagHeaderFieldPastRecord) {
  test::TempDir dir;
  std::string bag = SmallBag(dir);
  const size_t header = 13;  // "#ROSBAG V2.0\n", then the file header record's header length
  ASSERT_LT(Le32At(bag, header + 4), Le32At(bag, header));
  SetLe32(bag, header + 4, Le32At(bag, header) + 500);  // first field: 500 bytes longer than its header
  const fs::path path = WriteInput(dir, "bad.bag", bag);
  ExpectError<IoError>([&] {
    auto source = OpenBagSource(path);
    while (source->Next()) {
    }
  }, {"bad.bag", "damaged record at byte 13"});
}

// fuzz_rosbag (found reading rosbag_storage while fixing the finding above, not by the fuzzer yet):
// an index entry pointing outside its chunk makes rosbag read a message header at an arbitrary
// offset of the chunk buffer. Now the structure check sends the bag to the salvage path
// (records in file order), which still delivers the frames, with a warning.
TEST(FuzzRegression, RosbagIndexEntryOutsideChunk) {
  test::TempDir dir;
  std::string bag = SmallBag(dir);
  SetLe32(bag, FirstIndexEntry(bag) + 8, 0xfffffff0u);  // the first entry's offset
  const auto [frames, warned] = ReadWholeBag(WriteInput(dir, "bad_index.bag", bag), "index entry points at no message");
  EXPECT_TRUE(warned);
  EXPECT_EQ(frames, 2);
}

// fuzz_rosbag: an index entry's time with nanoseconds past a second and the seconds at their
// maximum made ros::Time throw std::runtime_error ("Time is out of dual 32-bit range") out of
// rosbag::Bag::open, past the reader. Now the bag is salvaged in file order, with a warning.
TEST(FuzzRegression, RosbagTimeOutOfRange) {
  test::TempDir dir;
  std::string bag = SmallBag(dir);
  const size_t entry = FirstIndexEntry(bag);
  SetLe32(bag, entry, 0xffffffffu);      // seconds
  SetLe32(bag, entry + 4, 0xffffffffu);  // nanoseconds
  std::pair<int, bool> result;
  ASSERT_NO_THROW(result = ReadWholeBag(WriteInput(dir, "bad_time.bag", bag), "rosbag cannot open it"));
  EXPECT_TRUE(result.second);
  EXPECT_EQ(result.first, 2);
}

// fuzz_pipeline_config: a map used as a key ("{ed: 1}: 2") threw YAML::TypedBadConversion out of
// ApplyPipelineYaml. Now a clear InvalidArgument.
TEST(FuzzRegression, PipelineConfigMapAsKey) {
  PipelineConfig config;
  ExpectError<InvalidArgument>([&] { ApplyPipelineYaml(config, "{ed: 1}: 2\n", "cfg.yml"); }, {"cfg.yml", "not a name"});
  ExpectError<InvalidArgument>([&] { ApplyPipelineYaml(config, "tracking:\n  [a]: 1\n", "cfg.yml"); },
                               {"cfg.yml", "under 'tracking'", "not a name"});
}

}  // namespace
}  // namespace rgbdhand

namespace rgbdhand {
namespace {

// fuzz_calibration: a line "-:  0" (a key that is just "-") sent cv::FileStorage into a loop.
// Keys must start with a letter, digit or '_' now.
TEST(FuzzRegression, CalibrationDashKeyHang) {
  test::TempDir dir;
  const fs::path path = WriteInput(dir, "calibration.yml", "%YAML:1.0\n---\n\n-:  0\n-: ");
  ExpectError<IoError>([&] { ReadCalibration(path); }, {"calibration.yml", "line 4", "expected 'key: value'"});
}

// fuzz_model: a skin forest marked as a classifier (is_classifier: 5) made OpenCV's RTrees::predict
// dereference class labels the file does not have (SEGV in SkinDetector::Detect). Refused on load.
TEST(FuzzRegression, SkinForestMarkedClassifier) {
  test::TempDir dir;
  std::string bytes =
      ReadBytes(fs::path(RGBDHAND_FUZZ_REGRESSIONS_DIR) / "fuzz_model" / "skin_forest_marked_classifier").substr(1);
  ASSERT_NE(bytes.find("is_classifier: 5"), std::string::npos);
  ExpectError<IoError>([&] { LoadSkinModel(WriteInput(dir, "forest.yml", bytes)); }, {"forest.yml", "regression forest"});
}

// fuzz_model: a forest in OpenCV's older format 2 without its var_type list crashed inside
// RTrees::read (SEGV). Only format 3 with var_type is handed to OpenCV.
TEST(FuzzRegression, SkinForestOldFormatWithoutVarType) {
  test::TempDir dir;
  std::string bytes =
      ReadBytes(fs::path(RGBDHAND_FUZZ_REGRESSIONS_DIR) / "fuzz_model" / "skin_forest_format2_read_segv").substr(1);
  ASSERT_NE(bytes.find("format: 2"), std::string::npos);
  ExpectError<IoError>([&] { LoadSkinModel(WriteInput(dir, "forest.yml", bytes)); }, {"forest.yml", "format 3"});
}

// fuzz_model: bins: 2000000 overflowed bins^3 (int) in SkinModel::Validate (UBSan), and bins near
// 2^31 overflow even in 64 bits. Now only a valid bin count is cubed, and the model is refused.
TEST(FuzzRegression, SkinModelBinsCubeOverflow) {
  test::TempDir dir;
  const fs::path path = WriteInput(dir, "skin.yml",
                                   "%YAML:1.0\n---\nkind: rgbdhand-skin-model\nversion: 1\nmethod: histogram\n"
                                   "bins: 2000000\ntheta: 1.\n");
  ExpectError<IoError>([&] { LoadSkinModel(path); }, {"skin.yml", "bins must be in 2..256"});
  const fs::path huge = WriteInput(dir, "huge.yml",
                                   "%YAML:1.0\n---\nkind: rgbdhand-skin-model\nversion: 1\nmethod: histogram\n"
                                   "bins: 2147483647\ntheta: 1.\n");
  ExpectError<IoError>([&] { LoadSkinModel(huge); }, {"huge.yml", "bins must be in 2..256"});
}

// fuzz_model: a forest whose var_type marks a feature categorical, with no category map, hit an
// OpenCV assertion (cmap != NULL) in SkinDetector::Detect. Such forests are refused on load. The
// input is the fuzzer's, kept in fuzz/regressions (its first byte selects the skin model reader).
TEST(FuzzRegression, SkinForestCategoricalVariable) {
  test::TempDir dir;
  const std::string bytes =
      ReadBytes(fs::path(RGBDHAND_FUZZ_REGRESSIONS_DIR) / "fuzz_model" / "skin_forest_categorical_var");
  ASSERT_GT(bytes.size(), 100u);
  const fs::path path = WriteInput(dir, "forest.yml", std::string_view(bytes).substr(1));
  ExpectError<IoError>([&] { LoadSkinModel(path); }, {"forest.yml", "categorical"});
}

}  // namespace
}  // namespace rgbdhand

// The libFuzzer harnesses of fuzz/, compiled into this suite with LLVMFuzzerTestOneInput renamed
// (tests/CMakeLists.txt).
#define RGBDHAND_FUZZ_HARNESS(name) extern "C" int RgbdhandFuzz_##name(const uint8_t* data, size_t size);
RGBDHAND_FUZZ_HARNESS(image)
RGBDHAND_FUZZ_HARNESS(tum_recording)
RGBDHAND_FUZZ_HARNESS(pair_recording)
RGBDHAND_FUZZ_HARNESS(calibration)
RGBDHAND_FUZZ_HARNESS(manifest)
RGBDHAND_FUZZ_HARNESS(ground_truth)
RGBDHAND_FUZZ_HARNESS(model)
RGBDHAND_FUZZ_HARNESS(pipeline_config)
RGBDHAND_FUZZ_HARNESS(rosbag)

namespace rgbdhand {
namespace {

// Every input kept under fuzz/regressions/<target>/ (the findings, minimised or not) goes through its
// target's harness: each must end in success or an rgbdhand::Error, never a crash, another exception
// or (in make sanitize) a memory error. A finding fixed without a test of its own is still covered.
TEST(FuzzRegression, KeptInputsReplayCleanly) {
  using Harness = int (*)(const uint8_t*, size_t);
  const std::map<std::string, Harness> harnesses = {
      {"fuzz_image", RgbdhandFuzz_image},
      {"fuzz_tum_recording", RgbdhandFuzz_tum_recording},
      {"fuzz_pair_recording", RgbdhandFuzz_pair_recording},
      {"fuzz_calibration", RgbdhandFuzz_calibration},
      {"fuzz_manifest", RgbdhandFuzz_manifest},
      {"fuzz_ground_truth", RgbdhandFuzz_ground_truth},
      {"fuzz_model", RgbdhandFuzz_model},
      {"fuzz_pipeline_config", RgbdhandFuzz_pipeline_config},
      {"fuzz_rosbag", RgbdhandFuzz_rosbag},
  };
  int replayed = 0;
  for (const auto& target : fs::directory_iterator(RGBDHAND_FUZZ_REGRESSIONS_DIR)) {
    if (!target.is_directory() || target.path().filename() == "unfixed") continue;
    const auto h = harnesses.find(target.path().filename().string());
    ASSERT_NE(h, harnesses.end()) << "no harness for " << target.path();
    for (const auto& input : fs::directory_iterator(target.path())) {
      const std::string bytes = ReadBytes(input.path());
      SCOPED_TRACE(input.path().string());
      EXPECT_NO_THROW(h->second(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()));
      ++replayed;
    }
  }
  EXPECT_GE(replayed, 20);
}

}  // namespace
}  // namespace rgbdhand
