// Gesture manifests: parsing, depth units, the relative-depth widening, crops, and the errors.

#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "rgbdhand/error.h"
#include "rgbdhand/gesture_manifest.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string ErrorOf(const fs::path& manifest) {
  try {
    ReadGestureManifest(manifest);
  } catch (const IoError& e) {
    return e.what();
  }
  return "no error";
}

class GestureManifest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(dir_.path() / "d");
    cv::Mat metric(60, 50, CV_16UC1, cv::Scalar(900));
    metric(cv::Rect(10, 10, 20, 20)).setTo(700);
    cv::imwrite((dir_.path() / "d" / "m.png").string(), metric);
    cv::Mat relative(240, 320, CV_8UC1, cv::Scalar(255));
    relative(cv::Rect(100, 80, 40, 40)).setTo(0);
    relative(cv::Rect(200, 80, 10, 10)).setTo(200);
    cv::imwrite((dir_.path() / "d" / "r.png").string(), relative);
    cv::Mat crop(112, 112, CV_8UC1, cv::Scalar(0));
    crop(cv::Rect(30, 30, 50, 60)).setTo(250);
    crop(cv::Rect(0, 0, 5, 5)).setTo(30);  // below the threshold (48)
    cv::imwrite((dir_.path() / "d" / "c.png").string(), crop);
    cv::imwrite((dir_.path() / "d" / "rgb.png").string(), cv::Mat(60, 50, CV_8UC3, cv::Scalar(10, 20, 30)));
    cv::imwrite((dir_.path() / "d" / "big.png").string(), cv::Mat(480, 640, CV_8UC3, cv::Scalar(1, 2, 3)));
  }
  fs::path Manifest(const std::string& body, const std::string& header =
                                                 "id,subject,label,color,depth,hand_crop,depth_unit_m") {
    const fs::path p = dir_.path() / "manifest.csv";
    WriteText(p, header + "\r\n" + body);
    return p;
  }
  test::TempDir dir_{"gesture-manifest"};
};

TEST_F(GestureManifest, ReadsSamplesWithUnitsAndPathsRelativeToTheManifest) {
  const auto samples = ReadGestureManifest(Manifest(
      "a1,A,a,d/rgb.png,d/m.png,,0.001\r\n"
      "s1,S4,G1,d/big.png,d/r.png,d/c.png,relative\r\n"));
  ASSERT_EQ(samples.size(), 2u);
  EXPECT_EQ(samples[0].id, "a1");
  EXPECT_EQ(samples[0].label, "a");
  EXPECT_EQ(samples[0].depth, dir_.path() / "d" / "m.png");
  EXPECT_TRUE(samples[0].hand_crop.empty());
  EXPECT_DOUBLE_EQ(samples[0].depth_unit_m, 0.001);
  EXPECT_EQ(samples[1].subject, "S4");
  EXPECT_DOUBLE_EQ(samples[1].depth_unit_m, 0);
  EXPECT_EQ(samples[1].line, 3);
}

TEST_F(GestureManifest, ColumnsMayComeInAnyOrder) {
  const auto samples = ReadGestureManifest(
      Manifest("0.001,d/m.png,x,A,k,,\n", "depth_unit_m,depth,id,subject,label,color,hand_crop"));
  ASSERT_EQ(samples.size(), 1u);
  EXPECT_EQ(samples[0].id, "x");
  EXPECT_EQ(samples[0].label, "k");
}

TEST_F(GestureManifest, MetricCropFrameGetsKinectFocalLengthAndItsColour) {
  const auto samples = ReadGestureManifest(Manifest("a1,A,a,d/rgb.png,d/m.png,,0.001\n"));
  const RgbdFrame f = ReadGestureFrame(samples[0]);
  ASSERT_EQ(f.depth.type(), CV_16UC1);
  EXPECT_EQ(f.depth.at<uint16_t>(15, 15), 700);
  EXPECT_DOUBLE_EQ(f.depth_unit_m, 0.001);
  EXPECT_NEAR(f.calibration.depth.fx, 575.8, 1e-9);
  EXPECT_EQ(f.calibration.depth.width, 50);
  EXPECT_NEAR(f.calibration.depth.cx, 24.5, 1e-9);
  ASSERT_TRUE(f.has_color());
  EXPECT_EQ(f.color.at<cv::Vec3b>(0, 0), cv::Vec3b(10, 20, 30));
}

TEST_F(GestureManifest, RelativeDepthIsWidenedWithSaturatedFarAsInvalid) {
  const auto samples = ReadGestureManifest(Manifest("s1,S4,G1,d/big.png,d/r.png,d/c.png,relative\n"));
  const RgbdFrame f = ReadGestureFrame(samples[0]);
  ASSERT_EQ(f.depth.type(), CV_16UC1);
  EXPECT_EQ(f.depth.at<uint16_t>(100, 120), 1) << "the nearest value 0 becomes 1, still valid";
  EXPECT_EQ(f.depth.at<uint16_t>(85, 205), 201);
  EXPECT_EQ(f.depth.at<uint16_t>(0, 0), 0) << "255 (far speckle) becomes invalid";
  EXPECT_DOUBLE_EQ(f.depth_unit_m, 0);
  EXPECT_FALSE(f.has_color()) << "unregistered colour of another size is left out";
  const cv::Mat crop = ReadGestureCrop(samples[0]);
  ASSERT_EQ(crop.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(crop), 50 * 60);
  EXPECT_EQ(crop.at<uint8_t>(40, 40), 255);
}

TEST_F(GestureManifest, ErrorsNameTheFileAndLine) {
  EXPECT_THAT(ErrorOf(Manifest("a1,A,a,,d/m.png,,0.001\n", "id,subject,label,color,depth,depth_unit_m")),
              HasSubstr("lacks the column 'hand_crop'"));
  EXPECT_THAT(ErrorOf(Manifest("a1,A,a,,d/m.png,,0.001\na2,A,a,d/m.png\n")), HasSubstr("manifest.csv:3: expected 7 cells"));
  EXPECT_THAT(ErrorOf(Manifest("a1,A,a,,d/m.png,,mm\n")), HasSubstr("depth_unit_m must be a number"));
  EXPECT_THAT(ErrorOf(Manifest("a1,A,a,,d/m.png,,0.001\na1,A,b,,d/m.png,,0.001\n")), HasSubstr("duplicate id a1"));
  EXPECT_THAT(ErrorOf(Manifest("")), HasSubstr("no samples"));
  EXPECT_THAT(ErrorOf(dir_.path() / "none.csv"), HasSubstr("none.csv"));

  const auto samples = ReadGestureManifest(Manifest("a1,A,a,,d/missing.png,,0.001\n"));
  try {
    ReadGestureFrame(samples[0]);
    FAIL() << "a missing depth file was accepted";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing.png"));
    EXPECT_THAT(e.what(), HasSubstr("a1"));
  }
  EXPECT_THROW(ReadGestureCrop(samples[0]), IoError) << "no crop in this sample";
}

}  // namespace
}  // namespace rgbdhand
