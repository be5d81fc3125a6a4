// rgbdhand synth: synthetic RGB-D recordings with exact ground truth (issue 3, docs/synth.md).

#include <cstdio>
#include <memory>
#include <sstream>

#include "cli.h"
#include "progress.h"
#include "rgbdhand/calibration_io.h"
#include "rgbdhand/error.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/synth.h"

namespace rgbdhand::cli {
namespace {

struct SynthOptions {
  std::string out;
  int frames = 0;
  uint64_t seed = 0;
  std::string gestures;
  int hands = 1;
  int people = 1;
  std::string noise = "kinect2";
  std::string color_size;
  std::string skin_tone = "random";
  std::string motion = "path";
  std::string calibration = "kinect_v2";
  std::string objects = "none";
  std::string object_categories;
  bool overwrite = false;
};

std::string Join(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

std::vector<Gesture> ParseGestures(const std::string& list) {
  std::vector<Gesture> out;
  if (list.empty()) return out;
  std::stringstream ss(list);
  std::string name;
  while (std::getline(ss, name, ',')) {
    const auto g = GestureFromString(name);
    if (!g)
      throw UsageError("--gestures: unknown gesture '" + name +
                       "' (known: " + Join(GestureNames()) + ")");
    out.push_back(*g);
  }
  if (out.empty()) throw UsageError("--gestures: the list is empty");
  return out;
}

cv::Size ParseSize(const std::string& text) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(text.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X')) {
    throw UsageError("--color-size: expected WxH such as 960x540 (got '" + text + "')");
  }
  if (w < 16 || h < 16 || w > 8192 || h > 8192) {
    throw UsageError("--color-size: width and height must be in 16..8192 (got '" + text + "')");
  }
  return {w, h};
}

double ParseSkinTone(const std::string& text) {
  if (text == "random") return -1;
  try {
    size_t used = 0;
    const double v = std::stod(text, &used);
    if (used == text.size() && v >= 0 && v <= 1) return v;
  } catch (const std::exception&) {
  }
  throw UsageError("--skin-tone: expected 'random' or a number in [0, 1] (got '" + text + "')");
}

void RunSynth(const SynthOptions& o, const GlobalOptions& g) {
  SynthParams params;
  params.frames = o.frames;
  params.gestures = ParseGestures(o.gestures);
  params.hands_per_person = o.hands;
  params.people = o.people;
  if (o.noise == "none") params.noise = NoDepthNoise();
  params.skin_tone = ParseSkinTone(o.skin_tone);
  params.motion = *MotionModeFromString(o.motion);     // checked by CLI::IsMember
  params.objects = *ObjectModeFromString(o.objects);  // checked by CLI::IsMember
  try {
    params.object_categories = ParseObjectCategories(o.object_categories);
  } catch (const InvalidArgument& e) {
    throw UsageError(std::string("--object-categories: ") + e.what());
  }
  if (!o.object_categories.empty() && params.object_categories.empty())
    throw UsageError("--object-categories: the list is empty");
  if (!params.object_categories.empty() && params.objects == ObjectMode::kNone) {
    Note(g, "synth: --object-categories has no effect without --objects held or table");
  }
  RgbdCalibration calibration = ResolveCalibration(o.calibration);
  if (!o.color_size.empty())
    calibration.color = ScaleIntrinsics(calibration.color, ParseSize(o.color_size));
  if (calibration.depth.HasDistortion() || calibration.color.HasDistortion()) {
    Note(g, "synth: the renderer is pinhole; the calibration's lens distortion is dropped");
  }
  const SynthSequence sequence(params, calibration, o.seed);

  RecordingWriter writer(o.out, sequence.calibration(), {.overwrite = o.overwrite});
  Progress progress("synth", o.frames, !g.quiet);
  char name[32];
  for (int i = 0; i < o.frames; ++i) {
    SynthFrame f = sequence.Render(i);
    std::snprintf(name, sizeof(name), "%06d.png", i);
    f.ground_truth.hand_mask = std::string("hand_masks/") + name;
    f.ground_truth.hand_mask_color = std::string("hand_masks_color/") + name;
    f.ground_truth.person_mask = std::string("person_masks/") + name;
    f.ground_truth.person_mask_color = std::string("person_masks_color/") + name;
    const bool with_objects = params.objects != ObjectMode::kNone;
    if (with_objects) {
      f.ground_truth.object_mask = std::string("object_masks/") + name;
      f.ground_truth.object_mask_color = std::string("object_masks_color/") + name;
    }
    writer.Write(f.frame, GroundTruthToJson(f.ground_truth));
    writer.WriteExtraImage(f.ground_truth.hand_mask, f.hand_mask);
    writer.WriteExtraImage(f.ground_truth.hand_mask_color, f.hand_mask_color);
    writer.WriteExtraImage(f.ground_truth.person_mask, f.person_mask);
    writer.WriteExtraImage(f.ground_truth.person_mask_color, f.person_mask_color);
    if (with_objects) {
      writer.WriteExtraImage(f.ground_truth.object_mask, f.object_mask);
      writer.WriteExtraImage(f.ground_truth.object_mask_color, f.object_mask_color);
    }
    progress.Update(i + 1);
  }
  writer.Close();
  progress.Finish();
  Note(g, "synth: wrote " + std::to_string(o.frames) + " frames to " + o.out);
}

}  // namespace

void AddSynthCommand(CLI::App& app, const GlobalOptions& g) {
  auto opts = std::make_shared<SynthOptions>();
  CLI::App* cmd = app.add_subcommand(
      "synth",
      "Render a synthetic RGB-D recording with exact ground truth: people raising articulated hands "
      "that move and change gesture, seen by the depth and colour cameras of a calibration.");
  cmd->footer(
      "Depth and colour come from one geometry, so they register through the calibration exactly;\n"
      "the Kinect v2 depth noise model can be switched off. Writes the project's recording format\n"
      "(depth/, rgb/, depth.txt, rgb.txt, calibration.yml) plus groundtruth.jsonl (one line per frame:\n"
      "hands, gestures, palm centres, fingertips, pointing rays) and 8-bit masks hand_masks/,\n"
      "hand_masks_color/, person_masks/, person_masks_color/ (pixel = hand or person id, 0 = none).\n"
      "With --objects held|table also object_masks/ and object_masks_color/ (pixel = object id) and\n"
      "an \"objects\" list per frame (id, category, hand_id, center_m, center_px, distance_m, size_m,\n"
      "mask_area_px).\n"
      "The same seed gives byte-identical output. See docs/synth.md.\n"
      "Example: rgbdhand synth --out /tmp/synth --frames 60 --seed 1 --gestures point,open "
      "--color-size 960x540\n"
      "Objects:  rgbdhand synth --out /tmp/held --frames 90 --seed 2 --objects held "
      "--object-categories cup,mug,bottle --color-size 960x540");
  cmd->add_option("--out", opts->out, "Output folder (must not exist unless --overwrite; written atomically)")
      ->required();
  cmd->add_flag("--overwrite", opts->overwrite, "Replace an existing output folder once the new one is complete");
  cmd->add_option("--frames", opts->frames, "Number of frames, 1..1000000")
      ->required()
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--seed", opts->seed, "Random seed (unsigned 64-bit); same seed, same bytes")
      ->required();
  cmd->add_option("--gestures", opts->gestures,
                  "Comma-separated gestures to draw from (default all): " + Join(GestureNames()));
  cmd->add_option("--hands", opts->hands, "Raised hands per person: 1 (right) or 2")
      ->check(CLI::IsMember({1, 2}))
      ->default_val(1);
  cmd->add_option("--people", opts->people,
                  "People in the scene: 1..6 (three or more stand side by side, each in their own "
                  "slice of the view; docs/synth.md)")
      ->check(CLI::Range(1, 6))
      ->default_val(1);
  cmd->add_option("--noise", opts->noise,
                  "Depth noise model: kinect2 (quantisation, z^2 Gaussian, edge holes and "
                  "flying pixels, grazing-angle losses, dropouts, 0.5-4.5 m range) or none")
      ->check(CLI::IsMember({"kinect2", "none"}))
      ->default_val("kinect2");
  cmd->add_option("--color-size", opts->color_size,
                  "Colour image size WxH; the calibration's colour intrinsics are scaled (default: "
                  "the calibration's)");
  cmd->add_option("--skin-tone", opts->skin_tone,
                  "random (per person) or 0 (very light) .. 1 (very dark)")
      ->default_val("random");
  cmd->add_option("--motion", opts->motion,
                  "path: hands and people move along smooth paths; static: nobody moves "
                  "(fingers still change gesture)")
      ->check(CLI::IsMember({"static", "path"}))
      ->default_val("path");
  cmd->add_option("--objects", opts->objects,
                  "Objects: none; held (the right hand of every person holds an object in a fist, "
                  "beside and just behind it, a new object at every gesture segment; the other "
                  "hand gestures as usual); table (2 to 4 objects standing on the table)")
      ->check(CLI::IsMember({"none", "held", "table"}))
      ->default_val("none");
  cmd->add_option("--object-categories", opts->object_categories,
                  "Comma-separated object categories to draw from (default all): " +
                      ObjectCategoryNames());
  cmd->add_option("--calibration", opts->calibration,
                  "Calibration YAML file or preset (" + Join(CameraPresetNames()) + ")")
      ->default_val("kinect_v2");
  cmd->callback([opts, &g] { RunSynth(*opts, g); });
}

}  // namespace rgbdhand::cli
