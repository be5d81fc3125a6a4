// rgbdhand reconstruct: a held object fused over a sequence into one coloured 3D model (issue 9,
// part 3; docs/reconstruct.md). Needs the optional Open3D component (rgbdhand::reconstruct); a
// build without it keeps the command, which then says how to get it.

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "progress.h"
#include "rgbdhand/camera.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/pipeline.h"
#include "rgbdhand/pipeline_config.h"
#if defined(RGBDHAND_HAVE_OPEN3D)
#include "rgbdhand/reconstruct.h"
#endif

namespace rgbdhand::cli {
namespace {

namespace fs = std::filesystem;

struct ReconstructOptions {
  InputOptions in;
  std::string out;
  bool cloud = false;
  std::string mask_from = "objects";
  std::string masks_dir;
  int object_id = 0;
  std::string frames;
  std::string config;
  std::vector<std::string> set;
  std::string report;
  // FusionParams, kept here so that the options exist in a build without Open3D too.
  double voxel_m = 0.003;
  double sdf_trunc_m = 0.012;
  double max_depth_m = 4.0;
  bool no_align = false;
  int icp_iterations = 30;
  double icp_max_distance_m = 0.02;
  int min_points = 200;
  double min_fitness = 0.3;
  int mask_erode_px = 1;
};

#if defined(RGBDHAND_HAVE_OPEN3D)

/// "A:B" (A inclusive, B exclusive; either may be left out) clipped to [0, n).
std::pair<int, int> ParseFrameRange(const std::string& text, int n) {
  if (text.empty()) return {0, n};
  const size_t colon = text.find(':');
  if (colon == std::string::npos) throw UsageError("--frames '" + text + "': expected A:B (for example 10:40, 10:, :40)");
  auto number = [&](const std::string& s, int fallback) {
    if (s.empty()) return fallback;
    size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != s.size() || v < 0) throw UsageError("--frames '" + text + "': '" + s + "' is not a frame index");
    return v;
  };
  const int a = number(text.substr(0, colon), 0);
  const int b = std::min(number(text.substr(colon + 1), n), n);
  if (a >= b) {
    throw UsageError("--frames '" + text + "' selects no frame (the input has " + std::to_string(n) + ")");
  }
  return {a, b};
}

/// Where the object's mask of each frame comes from.
class MaskSource {
 public:
  virtual ~MaskSource() = default;
  /// CV_8UC1 at depth size, or an empty Mat with `why` set when this frame has no mask.
  virtual cv::Mat Mask(int index, const RgbdFrame& frame, cv::Mat& color_at_depth, std::string& why) = 0;
  virtual std::string Describe() const = 0;
};

/// The held object the run pipeline finds next to a tracked hand (objects stage on).
class PipelineMasks : public MaskSource {
 public:
  PipelineMasks(PipelineConfig config, int hand_track_id) : pipeline_(Prepare(std::move(config))), track_(hand_track_id) {}
  cv::Mat Mask(int, const RgbdFrame& frame, cv::Mat& color_at_depth, std::string& why) override {
    const FrameResult r = pipeline_.Process(frame);
    if (!r.registered_color.empty()) color_at_depth = r.registered_color;
    const ObjectResult* pick = nullptr;
    for (const ObjectResult& o : r.objects) {
      if (track_ == 0 || o.hand_track_id == track_) {
        pick = &o;
        break;
      }
    }
    if (!pick) {
      why = track_ == 0 ? "no held object found" : "no object held by hand track " + std::to_string(track_);
      return {};
    }
    if (track_ == 0 && pick->hand_track_id > 0) track_ = pick->hand_track_id;  // follow this one from now on
    cv::Mat mask = cv::Mat::zeros(frame.depth.size(), CV_8UC1);
    const cv::Rect box = pick->object.bbox_px & cv::Rect({0, 0}, frame.depth.size());
    if (box.area() > 0 && pick->object.mask.size() == pick->object.bbox_px.size()) {
      pick->object.mask(box - pick->object.bbox_px.tl()).copyTo(mask(box));
    }
    return mask;
  }
  std::string Describe() const override {
    return track_ == 0 ? "the run pipeline's held objects" : "the object held by hand track " + std::to_string(track_);
  }

 private:
  static PipelineConfig Prepare(PipelineConfig c) {
    c.objects.enabled = true;
    c.registration.enabled = true;  // colour at depth for the model's colours
    return c;
  }
  Pipeline pipeline_;
  int track_ = 0;
};

/// The object masks of a synthetic recording's ground truth (rgbdhand synth --objects held).
class GroundTruthMasks : public MaskSource {
 public:
  GroundTruthMasks(const RecordingReader& reader, int object_id) : reader_(reader), id_(object_id) {}
  cv::Mat Mask(int index, const RgbdFrame& frame, cv::Mat&, std::string& why) override {
    const std::optional<std::string> line = reader_.GroundTruth(index);
    if (!line) {
      throw UsageError(reader_.info().path.string() + " has no ground truth (groundtruth.jsonl): --mask-from "
                       "ground-truth needs a synthetic recording (rgbdhand synth --objects held)");
    }
    const FrameGroundTruth gt = GroundTruthFromJson(*line);
    if (gt.object_mask.empty()) {
      throw UsageError(reader_.info().path.string() + " has no object masks in its ground truth (frame " +
                       std::to_string(index) + "): render it with rgbdhand synth --objects held");
    }
    if (id_ == 0) {  // the first held object in sight
      for (const ObjectGroundTruth& o : gt.objects) {
        if (o.hand_id != 0 && o.mask_area_px > 0) {
          id_ = o.id;
          break;
        }
      }
      if (id_ == 0) {
        why = "no held object in sight";
        return {};
      }
    }
    const ObjectGroundTruth* truth = nullptr;
    for (const ObjectGroundTruth& o : gt.objects) truth = o.id == id_ ? &o : truth;
    if (!truth) {
      why = "object " + std::to_string(id_) + " is not in this frame's ground truth";
      return {};
    }
    // A held object is replaced at each gesture segment: the model must stay one object's.
    if (!first_) {
      first_ = *truth;
    } else if (truth->category != first_->category || cv::norm(truth->size_m - first_->size_m) > 1e-6) {
      why = "object " + std::to_string(id_) + " is another object now (" + ToString(truth->category) + ")";
      return {};
    }
    const cv::Mat labels = ReadImage(reader_.info().path / gt.object_mask, "object mask");
    if (labels.type() != CV_8UC1 || labels.size() != frame.depth.size()) {
      throw IoError("object mask " + (reader_.info().path / gt.object_mask).string() +
                    " is not an 8-bit image of the depth size");
    }
    return labels == id_;
  }
  std::string Describe() const override { return "ground-truth object " + std::to_string(id_); }

 private:
  const RecordingReader& reader_;
  int id_ = 0;
  std::optional<ObjectGroundTruth> first_;
};

/// A folder of mask PNGs named like the depth frames (DIR/<depth file stem>.png).
class FolderMasks : public MaskSource {
 public:
  FolderMasks(const RecordingReader& reader, fs::path dir, int id) : reader_(reader), dir_(std::move(dir)), id_(id) {
    std::error_code ec;
    if (!fs::is_directory(dir_, ec)) throw IoError("--masks " + dir_.string() + ": no such folder");
  }
  cv::Mat Mask(int index, const RgbdFrame& frame, cv::Mat&, std::string& why) override {
    const fs::path file = dir_ / (reader_.entries()[index].depth_file.stem().string() + ".png");
    std::error_code ec;
    if (!fs::exists(file, ec)) {
      why = "no mask " + file.filename().string();
      return {};
    }
    const cv::Mat m = ReadImage(file, "mask");
    if (m.type() != CV_8UC1 || m.size() != frame.depth.size()) {
      throw IoError("mask " + file.string() + " is not an 8-bit single-channel image of the depth size");
    }
    return id_ > 0 ? cv::Mat(m == id_) : cv::Mat(m != 0);
  }
  std::string Describe() const override { return "masks in " + dir_.string(); }

 private:
  const RecordingReader& reader_;
  fs::path dir_;
  int id_ = 0;
};

std::string Extent(const ObjectFusion::MeshStats& s) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.3f x %.3f x %.3f m", s.max_m[0] - s.min_m[0], s.max_m[1] - s.min_m[1],
                s.max_m[2] - s.min_m[2]);
  return buf;
}

void RunReconstruct(const ReconstructOptions& o, const GlobalOptions& g) {
  FusionParams params;
  params.voxel_m = o.voxel_m;
  params.sdf_trunc_m = o.sdf_trunc_m;
  params.max_depth_m = o.max_depth_m;
  params.align = !o.no_align;
  params.icp_iterations = o.icp_iterations;
  params.icp_max_distance_m = o.icp_max_distance_m;
  params.min_points = o.min_points;
  params.min_fitness = o.min_fitness;
  params.mask_erode_px = o.mask_erode_px;
  ThrowIfInvalid(params.Validate(), "reconstruct");
  if (!o.masks_dir.empty() && o.mask_from != "objects") {
    throw UsageError("--masks DIR and --mask-from " + o.mask_from + " exclude each other");
  }

  const RecordingReader reader = OpenInput(o.in);
  const auto [first, last] = ParseFrameRange(o.frames, reader.size());
  std::unique_ptr<MaskSource> masks;
  if (!o.masks_dir.empty()) {
    masks = std::make_unique<FolderMasks>(reader, o.masks_dir, o.object_id);
  } else if (o.mask_from == "ground-truth") {
    masks = std::make_unique<GroundTruthMasks>(reader, o.object_id);
  } else {
    PipelineConfig config = o.config.empty() ? PipelineConfig{} : LoadPipelineConfig(o.config);
    for (const std::string& s : o.set) ApplyPipelineOverride(config, s);
    masks = std::make_unique<PipelineMasks>(std::move(config), o.object_id);
  }

  ObjectFusion fusion(reader.info().calibration.depth, params);
  nlohmann::json report_lines = nlohmann::json::array();
  std::map<std::string, int> skipped;  // reason (without numbers) -> frames
  Progress progress("reconstruct", last - first, !g.quiet);
  for (int i = first; i < last; ++i) {
    const RgbdFrame f = reader.Read(i);
    cv::Mat color_at_depth;
    std::string why;
    const cv::Mat mask = masks->Mask(i, f, color_at_depth, why);
    nlohmann::json line = {{"frame", i}};
    if (mask.empty()) {
      ++skipped[why];
      line["integrated"] = false;
      line["skipped_reason"] = why;
    } else {
      if (color_at_depth.empty() && f.has_color()) color_at_depth = ColorAtDepth(f.depth, f.color, f.calibration);
      const FusionFrameReport r = fusion.Integrate(f.depth, f.depth_unit_m, color_at_depth, mask);
      if (!r.integrated) ++skipped[r.skipped_reason.substr(0, r.skipped_reason.find(" ("))];
      line["integrated"] = r.integrated;
      if (!r.integrated) line["skipped_reason"] = r.skipped_reason;
      line["points"] = r.points;
      line["icp_fitness"] = r.icp_fitness;
      line["icp_rmse_m"] = r.icp_rmse_m;
      std::vector<double> pose;
      for (int k = 0; k < 16; ++k) pose.push_back(r.object_to_camera.val[k]);
      line["object_to_camera"] = pose;
    }
    report_lines.push_back(std::move(line));
    progress.Update(i - first + 1);
  }
  progress.Finish();
  const int frames = last - first;
  if (fusion.frames_integrated() == 0) {
    std::string reasons;
    for (const auto& [why, n] : skipped) reasons += (reasons.empty() ? "" : ", ") + why + " (" + std::to_string(n) + ")";
    throw std::runtime_error("reconstruct: none of the " + std::to_string(frames) + " frames could be integrated: " +
                             reasons + "; nothing written");
  }
  if (!o.report.empty()) {
    WriteFileAtomically(o.report, [&](const fs::path& tmp) {
      std::ofstream out(tmp);
      for (const nlohmann::json& l : report_lines) out << l.dump() << "\n";
      if (!out) throw IoError("cannot write " + o.report);
    });
  }
  std::string skipped_text;
  for (const auto& [why, n] : skipped) skipped_text += (skipped_text.empty() ? ": " : ", ") + why + " " + std::to_string(n);
  std::cout << "reconstruct: " << o.in.input << ", " << masks->Describe() << "\n"
            << "  frames " << frames << ": integrated " << fusion.frames_integrated() << ", skipped "
            << frames - fusion.frames_integrated() << skipped_text << "\n";
  if (o.cloud) {
    const int points = fusion.WriteCloudPly(o.out);
    const ObjectFusion::MeshStats s = ComputeMeshStats({.vertices_m = fusion.ExtractCloud().points_m});
    std::cout << "  cloud: " << points << " points, extent " << Extent(s) << " (object frame) -> " << o.out << "\n";
  } else {
    const ObjectFusion::MeshStats s = fusion.WriteMeshPly(o.out);
    std::cout << "  mesh: " << s.vertices << " vertices, " << s.triangles << " triangles, extent " << Extent(s)
              << " (object frame) -> " << o.out << "\n";
  }
}

#else  // built without Open3D

void RunReconstruct(const ReconstructOptions&, const GlobalOptions&) {
  throw std::runtime_error("this rgbdhand was built without Open3D: install libopen3d-dev and rebuild");
}

#endif

}  // namespace

void AddReconstructCommand(CLI::App& app, const GlobalOptions& g) {
  auto o = std::make_shared<ReconstructOptions>();
  CLI::App* cmd = app.add_subcommand(
      "reconstruct", "Fuse a held object over a sequence into one coloured 3D model (PLY mesh or cloud)");
  cmd->footer(
      "The camera stands still and the object moves in a hand: each frame's object cloud is aligned onto\n"
      "the model (point-to-plane ICP) and integrated into a TSDF volume (Open3D's ScalableTSDFVolume) in\n"
      "the object's frame: origin at the first frame's object centroid, axes along the depth camera's.\n"
      "Object masks: --mask-from objects (default) runs the run pipeline with its objects stage and follows\n"
      "one held object (the first found, or the one of hand track --object-id); --mask-from ground-truth\n"
      "takes a synthetic recording's object masks (rgbdhand synth --objects held; --object-id = object id);\n"
      "--masks DIR reads DIR/<depth file stem>.png (non-zero, or = --object-id, is the object).\n"
      "Example: rgbdhand synth --out held/ --frames 60 --objects held &&\n"
      "         rgbdhand reconstruct held/ --mask-from ground-truth --frames 0:30 --out object.ply\n"
      "Method, parameters, limits: docs/reconstruct.md. Needs the optional Open3D component (libopen3d-dev).");
  AddInputOptions(*cmd, o->in);
  cmd->add_option("--out", o->out, "Output PLY file (binary): the triangle mesh, or the cloud with --cloud")->required();
  cmd->add_flag("--cloud", o->cloud, "Write the model's surface points (with normals and colours) instead of the mesh");
  cmd->add_option("--mask-from", o->mask_from, "Where the object masks come from: objects (the run pipeline) or ground-truth")
      ->check(CLI::IsMember({"objects", "ground-truth"}))
      ->capture_default_str();
  cmd->add_option("--masks", o->masks_dir, "Folder of object masks named like the depth frames (DIR/<stem>.png)");
  cmd->add_option("--object-id", o->object_id,
                  "Which object: the hand track id holding it (objects), the object id (ground-truth, --masks); "
                  "0 = the first one found")
      ->check(CLI::Range(0, 1000000))
      ->capture_default_str();
  cmd->add_option("--frames", o->frames, "Frames A:B (A inclusive, B exclusive; 10:, :40), default all");
  cmd->add_option("--config", o->config, "Pipeline configuration YAML for --mask-from objects (run --print-config)");
  cmd->add_option("--set", o->set, "Override one pipeline configuration key, KEY=VALUE (repeatable)");
  cmd->add_option("--report", o->report, "Write one JSON line per frame (integrated, reason, ICP fitness, pose) here");
  cmd->add_option("--voxel-m", o->voxel_m, "TSDF voxel edge, metres")->check(CLI::Range(0.0005, 0.05))->capture_default_str();
  cmd->add_option("--sdf-trunc-m", o->sdf_trunc_m, "TSDF truncation distance, metres (>= 2 voxels)")
      ->check(CLI::Range(0.001, 0.5))
      ->capture_default_str();
  cmd->add_option("--max-depth-m", o->max_depth_m, "Ignore readings farther than this, metres")
      ->check(CLI::Range(0.01, 100.0))
      ->capture_default_str();
  cmd->add_flag("--no-align", o->no_align, "No ICP: the object is taken to stand still (every frame at the first pose)");
  cmd->add_option("--icp-iterations", o->icp_iterations, "ICP iterations per frame")->check(CLI::Range(1, 1000))->capture_default_str();
  cmd->add_option("--icp-max-distance-m", o->icp_max_distance_m, "ICP correspondence distance, metres")
      ->check(CLI::Range(0.0001, 0.5))
      ->capture_default_str();
  cmd->add_option("--min-points", o->min_points, "Skip frames with fewer object points")->check(CLI::Range(10, 100000000))->capture_default_str();
  cmd->add_option("--min-fitness", o->min_fitness, "Skip frames whose ICP fitness is below this")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  cmd->add_option("--mask-erode-px", o->mask_erode_px, "Erode each mask by this many pixels first (outline pixels mix object and background)")
      ->check(CLI::Range(0, 20))
      ->capture_default_str();
  cmd->callback([o, &g] { RunReconstruct(*o, g); });
}

}  // namespace rgbdhand::cli
