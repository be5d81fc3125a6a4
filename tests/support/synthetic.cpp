#include "support/synthetic.h"

#include <string>

#include <opencv2/imgproc.hpp>

#include "rgbdhand/hand_shape.h"
#include "rgbdhand/recording.h"

namespace rgbdhand::test {

RgbdCalibration SmallCalibration(const Extrinsics& depth_to_color, double depth_unit_m) {
  RgbdCalibration c;
  c.name = "small_test";
  c.depth = {50.0, 50.0, 31.5, 23.5, 64, 48, {}};
  c.color = {100.0, 100.0, 63.5, 47.5, 128, 96, {}};
  c.depth_to_color = depth_to_color;
  c.depth_unit_m = depth_unit_m;
  return c;
}

cv::Mat PlaneDepth(const CameraIntrinsics& k, double z_m, double depth_unit_m) {
  return cv::Mat(k.height, k.width, CV_16UC1, cv::Scalar(std::round(z_m / depth_unit_m)));
}

cv::Mat CoordinateColor(cv::Size size) {
  cv::Mat m(size, CV_8UC3);
  for (int r = 0; r < size.height; ++r) {
    for (int c = 0; c < size.width; ++c) m.at<cv::Vec3b>(r, c) = cv::Vec3b(uchar(c % 256), uchar(r % 256), 128);
  }
  return m;
}

cv::Mat BoxOnPlaneDepth(cv::Size size, const cv::Rect& box, double box_m, double background_m,
                        double depth_unit_m) {
  cv::Mat d(size, CV_16UC1, cv::Scalar(std::round(background_m / depth_unit_m)));
  d(box & cv::Rect(0, 0, size.width, size.height)).setTo(std::round(box_m / depth_unit_m));
  return d;
}

RgbdFrame BoxFrame(const RgbdCalibration& calibration, int index, int64_t timestamp_us) {
  RgbdFrame f;
  f.calibration = calibration;
  f.depth_unit_m = calibration.depth_unit_m;
  f.depth = BoxOnPlaneDepth(calibration.depth.size(), cv::Rect(10 + index, 12, 16, 12), 0.8, 1.6,
                            calibration.depth_unit_m);
  f.depth.at<uint16_t>(0, 0) = 0;  // one hole, so hole filling has work
  f.color = CoordinateColor(calibration.color.size());
  f.timestamp_us = timestamp_us;
  f.color_timestamp_us = timestamp_us;
  f.index = index;
  return f;
}

void WriteBoxRecording(const std::filesystem::path& dir, const RgbdCalibration& calibration, int n,
                       const std::vector<int64_t>& color_offsets_us, bool with_ground_truth) {
  RecordingWriter writer(dir, calibration);
  for (int i = 0; i < n; ++i) {
    RgbdFrame f = BoxFrame(calibration, i, 1'000'000 + int64_t(i) * 33'333);
    f.color_timestamp_us = f.timestamp_us + color_offsets_us[size_t(i) % color_offsets_us.size()];
    writer.Write(f, with_ground_truth ? "{\"frame\":" + std::to_string(i) + "}" : "");
  }
  writer.Close();
}

cv::Mat AsRoi(const cv::Mat& m) {
  cv::Mat big(m.rows + 6, m.cols + 10, m.type(), cv::Scalar::all(7));
  cv::Mat roi = big(cv::Rect(4, 3, m.cols, m.rows));
  m.copyTo(roi);
  return roi;
}

std::optional<HandObservation> DescribeTruthHand(const SynthFrame& frame, int hand_id) {
  const cv::Mat truth = frame.hand_mask == hand_id;
  const cv::Rect box = cv::boundingRect(truth);
  if (box.area() == 0) return std::nullopt;
  return DescribeHand(truth(box), box,
                      {frame.frame.depth, frame.frame.depth_unit_m, frame.frame.calibration.depth});
}

}  // namespace rgbdhand::test
