#include <cmath>
#include <iostream>

#include <opencv2/imgproc.hpp>

#include "cli.h"
#include "rgbdhand/image_io.h"
#include "progress.h"

namespace rgbdhand::cli {

RecordingOptions InputOptions::ToRecordingOptions() const {
  RecordingOptions o;
  o.color_path = color;
  o.calibration = calibration;
  o.max_drift_us = std::llround(max_drift_ms * 1000.0);
  return o;
}

void AddInputOptions(CLI::App& cmd, InputOptions& in) {
  cmd.add_option("INPUT", in.input,
                 "Recording: a TUM-layout folder (depth.txt, rgb.txt), a folder of colour/depth pairs "
                 "(depth/ + color/ or NAME_depth.png + NAME_color.png), or one 16-bit depth image")
      ->required();
  cmd.add_option("--color", in.color, "Colour image for a single depth-image INPUT");
  std::string presets;
  for (const auto& n : CameraPresetNames()) presets += (presets.empty() ? "" : ", ") + n;
  cmd.add_option("--calibration", in.calibration,
                 "Calibration YAML file or preset (" + presets +
                     "); default: the recording's calibration.yml, else a preset by depth resolution");
  cmd.add_option("--max-drift-ms", in.max_drift_ms,
                 "Largest colour/depth timestamp difference paired into one frame, milliseconds")
      ->default_val(20.0)
      ->check(CLI::Range(0.0, 10000.0));
}

RecordingReader OpenInput(const InputOptions& in) {
  return RecordingReader::Open(in.input, in.ToRecordingOptions());
}

void TransformRecording(const RecordingReader& reader, const std::string& out, bool overwrite,
                        const RgbdCalibration& calibration,
                        const std::function<RgbdFrame(const RgbdFrame&)>& transform,
                        const std::string& label, const GlobalOptions& g) {
  RecordingWriter writer(out, calibration, {.overwrite = overwrite});
  Progress progress(label, reader.size(), !g.quiet);
  for (int i = 0; i < reader.size(); ++i) {
    RgbdFrame frame = transform(reader.Read(i));
    frame.calibration = calibration;
    writer.Write(frame, reader.GroundTruth(i).value_or(""));
    progress.Update(i + 1);
  }
  writer.Close();
  progress.Finish();
}

bool IsImagePath(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (auto& ch : ext) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  return ext == ".png" || ext == ".tif" || ext == ".tiff" || ext == ".pgm" || ext == ".jpg" || ext == ".ppm";
}

void WriteConfusionHeatMap(const std::string& path, const std::vector<std::string>& labels,
                           const std::vector<std::vector<int>>& confusion) {
  const int k = static_cast<int>(labels.size());
  const int cell = 36, margin = 70;
  cv::Mat img(margin + k * cell + 10, margin + k * cell + 10, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(img, "truth \\ predicted", {4, 14}, cv::FONT_HERSHEY_SIMPLEX, 0.38, {0, 0, 0}, 1, cv::LINE_AA);
  for (int r = 0; r < k; ++r) {
    const std::vector<int>& counts = confusion[static_cast<size_t>(r)];
    int row = 0;
    for (int c = 0; c < k; ++c) row += counts[static_cast<size_t>(c)];
    const std::string name = labels[static_cast<size_t>(r)].substr(0, 6);
    cv::putText(img, name, {4, margin + r * cell + cell / 2 + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1,
                cv::LINE_AA);
    cv::putText(img, name, {margin + r * cell + 2, margin - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.35, {0, 0, 0}, 1,
                cv::LINE_AA);
    for (int c = 0; c < k; ++c) {
      const int n = counts[static_cast<size_t>(c)];
      const double v = row ? double(n) / row : 0;
      const cv::Scalar colour(255 * (1 - v), 255 * (1 - v), 255 - 100 * v);
      const cv::Rect box(margin + c * cell, margin + r * cell, cell - 1, cell - 1);
      cv::rectangle(img, box, colour, cv::FILLED);
      if (n) {
        cv::putText(img, std::to_string(n), {box.x + 4, box.y + cell / 2 + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                    v > 0.5 ? cv::Scalar(255, 255, 255) : cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
      }
    }
  }
  WriteImage(path, img);
}

void Note(const GlobalOptions& g, const std::string& message) {
  if (!g.quiet) std::cerr << message << "\n";
}

}  // namespace rgbdhand::cli
