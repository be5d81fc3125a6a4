// rgbdhand train objects / eval objects (issue 9; docs/objects.md): objects held in the hand,
// segmented next to each hand by the pipeline's object stage, described by HOG + metric features
// and named by a linear SVM.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli.h"
#include "progress.h"
#include "rgbdhand/camera.h"
#include "rgbdhand/calibration_io.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/object_model_io.h"
#include "rgbdhand/objects.h"
#include "rgbdhand/pipeline.h"
#include "rgbdhand/skin.h"
#include "rgbdhand/synth.h"

namespace rgbdhand::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// ---- where frames come from -------------------------------------------------------------------

struct SourceOptions {
  std::string input;                // a synthetic recording (rgbdhand synth --objects held)
  int frames = 0;                   // > 0: render this many frames instead
  uint64_t seed = 1;
  int people = 1;
  int frame_step = 10;              // render every this-th frame of a frames x step sequence
  std::string color_size = "960x540";
  std::string skin = "ycbcr";       // the pipeline's skin stage (a fixed-rule method) or none
  double min_visible_px = 80;       // held objects with fewer visible pixels are not counted
};

void AddSourceOptions(CLI::App& cmd, SourceOptions& o, uint64_t default_seed) {
  o.seed = default_seed;
  cmd.add_option("--frames", o.frames, "Render this many synthetic held-object frames (noise on, Kinect v2), in sequences of 20 with seeds derived from --seed (people 1 to 3 m away)")
      ->check(CLI::Range(1, 1000000));
  cmd.add_option("--seed", o.seed, "Seed of the synthetic frames")->capture_default_str();
  cmd.add_option("--people", o.people, "People per synthetic frame (1 or 2)")
      ->check(CLI::Range(1, 2))
      ->capture_default_str();
  cmd.add_option("--frame-step", o.frame_step,
                 "Use every this-th frame of a --frames x step sequence (more objects and poses per frame rendered)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd.add_option("--color-size", o.color_size, "Colour size of the synthetic frames, WxH")->capture_default_str();
  cmd.add_option("--skin", o.skin,
                 "Skin stage of the pipeline: a fixed-rule method (ycbcr, hsv, fix) or none; with skin the hand "
                 "mask's non-skin pixels may be the object's (docs/objects.md)")
      ->capture_default_str();
  cmd.add_option("--min-visible-px", o.min_visible_px, "Held objects smaller than this in the depth image are "
                                                       "not counted")
      ->capture_default_str();
}

struct SourceFrame {
  RgbdFrame frame;
  FrameGroundTruth truth;
  cv::Mat object_mask;  // CV_8UC1 object id at depth size
};

class FrameProvider {
 public:
  explicit FrameProvider(const SourceOptions& o) {
    if (o.frames > 0) {
      // Sequences of kSequenceFrames used frames each, every one with its own seed, so that people
      // stand at every distance of the usable range (a person keeps about one distance within a
      // sequence) and the same --seed always gives the same frames.
      SynthParams sp;
      sp.frames = std::min(o.frames, kSequenceFrames) * o.frame_step;
      step_ = o.frame_step;
      sp.people = o.people;
      sp.objects = ObjectMode::kHeld;
      RgbdCalibration calibration = PresetCalibration(CameraPreset::kKinectV2);
      int w = 0, h = 0;
      if (std::sscanf(o.color_size.c_str(), "%dx%d", &w, &h) != 2 || w < 16 || h < 16 || w > 8192 || h > 8192)
        throw UsageError("--color-size: expected WxH such as 960x540 (got '" + o.color_size + "')");
      calibration.color = ScaleIntrinsics(calibration.color, {w, h});
      for (int first = 0; first < o.frames; first += kSequenceFrames) {
        const uint64_t seed = o.seed * 1000003ULL + static_cast<uint64_t>(first / kSequenceFrames);
        synth_.emplace_back(sp, calibration, seed);
      }
      size_ = o.frames;
    } else {
      if (o.input.empty()) throw UsageError("give an INPUT recording or --frames N");
      reader_.emplace(RecordingReader::Open(o.input));
      if (!reader_->info().has_ground_truth)
        throw UsageError("objects: " + o.input + " has no groundtruth.jsonl (rgbdhand synth --objects held writes one)");
      input_ = o.input;
      size_ = reader_->size();
    }
  }
  int size() const { return size_; }
  SourceFrame Get(int i) const {
    SourceFrame out;
    if (!synth_.empty()) {
      SynthFrame f = synth_[size_t(i / kSequenceFrames)].Render((i % kSequenceFrames) * step_);
      out.frame = std::move(f.frame);
      out.truth = std::move(f.ground_truth);
      out.object_mask = f.object_mask;
    } else {
      out.frame = reader_->Read(i);
      out.truth = GroundTruthFromJson(reader_->GroundTruth(i).value_or("{}"));
      if (out.truth.object_mask.empty())
        throw IoError("frame " + std::to_string(i) + " of " + input_ + " has no object_mask in its ground truth "
                      "(rgbdhand synth --objects held)");
      cv::Mat m = ReadImage(fs::path(input_) / out.truth.object_mask, "object mask");
      if (m.channels() > 1) cv::extractChannel(m, m, 0);
      if (m.depth() != CV_8U) m.convertTo(m, CV_8U);
      out.object_mask = m;
    }
    if (out.object_mask.empty()) out.object_mask = cv::Mat::zeros(out.frame.depth.size(), CV_8UC1);
    return out;
  }

 private:
  static constexpr int kSequenceFrames = 20;
  std::vector<SynthSequence> synth_;
  std::optional<RecordingReader> reader_;
  std::string input_;
  int size_ = 0;
  int step_ = 1;
};

PipelineConfig DetectorConfig(const SourceOptions& o, const ObjectSegmentParams& seg, const std::string& model,
                              bool registration) {
  PipelineConfig c;
  c.features.enabled = false;
  c.classification.enabled = false;
  c.pointing.enabled = false;
  c.tracking.enabled = false;
  c.skin.enabled = o.skin != "none";
  if (c.skin.enabled) c.skin.params.method = SkinMethodFromString(o.skin);
  c.registration.enabled = registration;
  c.objects.enabled = true;
  c.objects.segment = seg;
  c.objects.model = model;
  return c;
}

/// The ground-truth object a detection lies on: the held object covering most of its pixels, when
/// that is at least `min_fraction` of them. Returns the index into truth.objects or -1, and the
/// overlap in pixels.
std::pair<int, int> MatchObject(const DetectedObject& d, const SourceFrame& f, double min_fraction) {
  std::map<int, int> count;
  for (int r = 0; r < d.mask.rows; ++r) {
    const uint8_t* m = d.mask.ptr<uint8_t>(r);
    const uint8_t* g = f.object_mask.ptr<uint8_t>(r + d.bbox_px.y) + d.bbox_px.x;
    for (int c = 0; c < d.mask.cols; ++c)
      if (m[c] && g[c]) ++count[g[c]];
  }
  int best = -1, best_n = 0;
  for (size_t i = 0; i < f.truth.objects.size(); ++i) {
    const ObjectGroundTruth& o = f.truth.objects[i];
    if (o.hand_id == 0) continue;
    const auto it = count.find(o.id);
    if (it != count.end() && it->second > best_n) best = static_cast<int>(i), best_n = it->second;
  }
  if (best < 0 || best_n < min_fraction * std::max(d.area_px, 1)) return {-1, 0};
  return {best, best_n};
}

// ---- train objects ----------------------------------------------------------------------------

struct TrainOptions {
  SourceOptions source;
  std::string manifest, calibration, out;
  double svm_c = ObjectTrainParams{}.svm_c;
  double scalar_weight = ObjectTrainParams{}.scalar_weight;
  double min_overlap = 0.5;
  bool edges = false;
  bool color = true;
  bool color_match = true;
  double color_context = ObjectFeatureParams{}.color_context;
  int color_window = ObjectFeatureParams{}.color_window_px;
  std::string dump;  // folder for pictures of each frame's detections (debugging)
};

/// A picture of a frame's detections: depth in grey, the ground-truth objects green, the hands blue,
/// the detections red (overlaps yellow / magenta).
void DumpDetections(const fs::path& path, const SourceFrame& f, const FrameResult& r) {
  cv::Mat grey;
  f.frame.depth.convertTo(grey, CV_8U, 255.0 / 4500.0);
  cv::Mat img;
  cv::cvtColor(grey, img, cv::COLOR_GRAY2BGR);
  img *= 0.6;
  std::vector<cv::Mat> ch;
  cv::split(img, ch);
  ch[1].setTo(200, f.object_mask > 0);
  for (const HandResult& h : r.hands) ch[0](h.hand.bbox_px).setTo(255, h.hand.mask);
  for (const ObjectResult& o : r.objects) ch[2](o.object.bbox_px).setTo(255, o.object.mask);
  cv::merge(ch, img);
  for (const HandResult& h : r.hands) cv::line(img, h.hand.wrist_a_px, h.hand.wrist_b_px, {255, 255, 0}, 1);
  if (!r.hands.empty()) {  // the first hand's surroundings, magnified
    const cv::Rect b = r.hands.front().hand.bbox_px;
    const cv::Rect crop = cv::Rect(b.x - 50, b.y - 50, b.width + 100, b.height + 100) & cv::Rect(0, 0, img.cols, img.rows);
    cv::resize(img(crop), img, {}, 4, 4, cv::INTER_NEAREST);
  }
  WriteImage(path, img);
}

struct Samples {
  std::vector<std::vector<float>> x;
  std::vector<std::string> y;
};

Samples SyntheticSamples(const TrainOptions& o, const ObjectFeatureParams& fp, const ObjectSegmentParams& sp,
                         const GlobalOptions& g) {
  const FrameProvider frames(o.source);
  const Pipeline pipeline(DetectorConfig(o.source, sp, "", fp.edge_channel));
  Samples s;
  int detections = 0, unmatched = 0;
  Progress p("rendering and segmenting synthetic frames", frames.size(), !g.quiet);
  for (int i = 0; i < frames.size(); ++i) {
    const SourceFrame f = frames.Get(i);
    const FrameResult r = pipeline.Analyze(f.frame);
    bool matched = false;
    for (const ObjectResult& obj : r.objects) {
      ++detections;
      const auto [gi, overlap] = MatchObject(obj.object, f, o.min_overlap);
      if (gi < 0) {
        ++unmatched;
        continue;
      }
      matched = true;
      const ObjectContext ctx{.depth = f.frame.depth, .depth_unit_m = f.frame.depth_unit_m,
                              .intrinsics = f.frame.calibration.depth, .skin_at_depth = {},
                              .color_at_depth = r.registered_color,
                              .color = fp.color_channel ? PointingColorOf(f.frame) : ColorView{}};
      s.x.push_back(ObjectFeatures(ctx, obj.object, fp));
      s.y.push_back(ToString(f.truth.objects[static_cast<size_t>(gi)].category));
    }
    if (!o.dump.empty()) {
      fs::create_directories(o.dump);
      bool held = false;
      for (const ObjectGroundTruth& t : f.truth.objects) held |= t.hand_id != 0 && t.mask_area_px >= o.source.min_visible_px;
      char name[48];
      std::snprintf(name, sizeof name, "%06d%s.png", i, matched ? "" : held ? "_missed" : "_none");
      DumpDetections(fs::path(o.dump) / name, f, r);
    }
    p.Update(i + 1);
  }
  p.Finish();
  Note(g, "train objects: " + std::to_string(detections) + " detections, " + std::to_string(unmatched) +
              " not on a held object (dropped), " + std::to_string(s.x.size()) + " samples");
  return s;
}

Samples ManifestSamples(const TrainOptions& o, const ObjectFeatureParams& fp, const ObjectSegmentParams& sp,
                        const GlobalOptions& g) {
  const std::vector<ObjectSample> rows = ReadObjectManifest(o.manifest);
  Samples s;
  Progress p("reading " + o.manifest, static_cast<int64_t>(rows.size()), !g.quiet);
  int skipped = 0, blank_color = 0;
  for (size_t i = 0; i < rows.size(); ++i) {
    const ObjectSample& row = rows[i];
    const std::string where = "object manifest " + o.manifest + ":" + std::to_string(row.line);
    const cv::Mat depth = ReadDepthImage(row.depth);
    cv::Mat mask = ReadImage(row.mask, where + ": mask");
    if (mask.channels() > 1) cv::extractChannel(mask, mask, 0);
    if (mask.size() != depth.size())
      throw IoError(where + ": mask " + row.mask.string() + " is not the depth image's size");
    RgbdCalibration calib;
    if (!o.calibration.empty()) {
      calib = ResolveCalibration(o.calibration);
    } else {
      const auto preset = PresetForDepthSize(depth.size());
      calib = preset ? PresetCalibration(*preset) : GenericCalibration(depth.size(), depth.size(), row.depth_unit_m);
    }
    if (calib.depth.size() != depth.size())
      throw IoError(where + ": the calibration's depth size does not match " + row.depth.string());
    cv::Mat color, color_frame;
    if (!row.color.empty()) {
      color = ReadColorImage(row.color);
      // The colour-context channel maps through the calibration; colour edges need it at depth size.
      if (fp.color_channel && color.size() == calib.color.size()) color_frame = color;
      else if (fp.color_channel) ++blank_color;
      if (color.size() != depth.size()) color = cv::Mat();
    }
    if (fp.edge_channel && color.empty())
      throw IoError(where + ": --edges needs a colour image of the depth image's size");
    cv::Mat mask8 = mask != 0;
    const ObjectContext ctx{.depth = depth, .depth_unit_m = row.depth_unit_m, .intrinsics = calib.depth,
                            .skin_at_depth = {}, .color_at_depth = color,
                            .color = {color_frame, calib.color, calib.depth_to_color}};
    const std::optional<DetectedObject> obj = ObjectFromMask(ctx, mask8, 0, sp);
    if (!obj) {
      ++skipped;
      continue;
    }
    s.x.push_back(ObjectFeatures(ctx, *obj, fp));
    s.y.push_back(row.label);
    p.Update(static_cast<int64_t>(i + 1));
  }
  p.Finish();
  if (skipped) Note(g, "train objects: " + std::to_string(skipped) + " samples with an empty mask or no depth skipped");
  if (blank_color)
    Note(g, "train objects: " + std::to_string(blank_color) +
                " samples have colour of another size than the calibration's colour camera: their colour channel "
                "is blank (give --calibration, or --no-color)");
  return s;
}

void RunTrain(const TrainOptions& o, const GlobalOptions& g) {
  if (o.manifest.empty() == (o.source.frames <= 0))
    throw UsageError("train objects: give either --manifest FILE.csv or --frames N");
  ObjectFeatureParams fp;
  fp.edge_channel = o.edges;
  fp.color_channel = o.color;
  fp.color_match_channel = o.color && o.color_match;
  fp.color_context = o.color_context;
  fp.color_window_px = o.color_window;
  // A manifest's masks come without their hand, so its crops cannot be mirrored to put the hand on
  // the left; the model must then never mirror, or the pipeline's crops (which have a hand) would
  // differ from the training ones.
  fp.mirror = o.manifest.empty();
  const ObjectSegmentParams sp;
  const Samples s = o.manifest.empty() ? SyntheticSamples(o, fp, sp, g) : ManifestSamples(o, fp, sp, g);
  std::map<std::string, int> counts;
  for (const std::string& l : s.y) ++counts[l];
  if (counts.size() < 2)
    throw CheckFailed("train objects: at least 2 categories are needed (got " + std::to_string(counts.size()) +
                      " among " + std::to_string(s.y.size()) + " samples)");
  std::printf("samples: %zu\n", s.y.size());
  for (const auto& [label, n] : counts) std::printf("  %-8s %d\n", label.c_str(), n);
  const auto t0 = Clock::now();
  const ObjectModel model =
      TrainObjectClassifier(s.x, s.y, fp, sp, ObjectTrainParams{.svm_c = o.svm_c, .scalar_weight = o.scalar_weight});
  std::printf("trained in %.1f s, %d features, training accuracy %.2f %%\n", MsSince(t0) / 1000,
              fp.Length(), 100 * model.training_accuracy);
  SaveObjectModel(o.out, model);
  Note(g, "object model: " + o.out);
}

// ---- eval objects -----------------------------------------------------------------------------

struct EvalOptions {
  SourceOptions source;
  std::string model, json, heatmap;
  double min_overlap = 0.5;
};

struct DistanceStats {
  std::vector<double> err;
};

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const double t = pos - static_cast<double>(i);
  return i + 1 < v.size() ? v[i] * (1 - t) + v[i + 1] * t : v[i];
}

void RunEval(const EvalOptions& o, const GlobalOptions& g) {
  if (o.source.frames <= 0 && o.source.input.empty()) throw UsageError("eval objects: give INPUT or --frames N");
  if (o.source.frames > 0 && !o.source.input.empty())
    throw UsageError("eval objects: give INPUT or --frames N, not both");
  const ObjectModel model = LoadObjectModel(o.model);
  const FrameProvider frames(o.source);
  const Pipeline pipeline(DetectorConfig(o.source, model.segment, o.model, model.features.edge_channel));
  const std::vector<std::string>& labels = model.labels;
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < labels.size(); ++i) index[labels[i]] = i;
  std::vector<std::string> truth_labels = labels;  // truth categories the model does not know get a row too
  std::vector<std::vector<int>> confusion;

  int visible = 0, detected = 0, false_detections = 0, correct = 0, hands = 0, detections = 0;
  double object_ms = 0;
  std::vector<double> iou;
  // distance errors by bin: [1, 2) m, [2, 3) m, other; after classification and before (category-free)
  const std::vector<std::string> bins = {"1-2 m", "2-3 m", "other"};
  std::vector<std::vector<double>> dist_err(3), dist_err_free(3);
  std::vector<std::pair<std::string, std::string>> pairs;  // truth, predicted (matched)
  nlohmann::json per_object = nlohmann::json::array();    // every counted held object, found or not
  Progress p("evaluating objects", frames.size(), !g.quiet);
  for (int i = 0; i < frames.size(); ++i) {
    const SourceFrame f = frames.Get(i);
    const FrameResult r = pipeline.Analyze(f.frame);
    hands += static_cast<int>(r.hands.size());
    object_ms += r.timing_ms.objects;
    std::set<int> counted;
    for (size_t gi = 0; gi < f.truth.objects.size(); ++gi) {
      const ObjectGroundTruth& t = f.truth.objects[gi];
      if (t.hand_id != 0 && t.mask_area_px >= o.source.min_visible_px) ++visible, counted.insert(static_cast<int>(gi));
    }
    std::map<int, std::pair<int, const DetectedObject*>> best;  // truth index -> overlap, detection
    for (const ObjectResult& obj : r.objects) {
      ++detections;
      const auto [gi, overlap] = MatchObject(obj.object, f, o.min_overlap);
      if (gi < 0 || !counted.count(gi)) {
        if (gi < 0) ++false_detections;
        continue;
      }
      auto& b = best[gi];
      if (overlap > b.first) {
        if (b.second) ++false_detections;  // a second detection of the same object
        b = {overlap, &obj.object};
      } else {
        ++false_detections;
      }
    }
    for (const int gi : counted) {
      if (best.count(gi)) continue;
      const ObjectGroundTruth& t = f.truth.objects[static_cast<size_t>(gi)];
      per_object.push_back({{"frame", i}, {"object", t.id}, {"hand_id", t.hand_id}, {"label", ToString(t.category)},
                            {"visible_px", t.mask_area_px}, {"distance_m", t.distance_m},
                            {"size_m", {t.size_m[0], t.size_m[1], t.size_m[2]}}, {"detected", false}});
    }
    for (const auto& [gi, b] : best) {
      const ObjectGroundTruth& t = f.truth.objects[static_cast<size_t>(gi)];
      const DetectedObject& d = *b.second;
      ++detected;
      const std::string truth = ToString(t.category);
      pairs.emplace_back(truth, d.category);
      correct += d.category == truth;
      iou.push_back(double(b.first) / (d.area_px + t.mask_area_px - b.first));
      const int bin = t.distance_m >= 1 && t.distance_m < 2 ? 0 : t.distance_m >= 2 && t.distance_m < 3 ? 1 : 2;
      dist_err[static_cast<size_t>(bin)].push_back(std::abs(d.distance_m - t.distance_m));
      const double free_push = ObjectCenterPushM("", d.extent_m[0], model.segment.center_push_fraction);
      const double free_d = std::sqrt(d.surface_center_m.dot(d.surface_center_m)) + free_push;
      dist_err_free[static_cast<size_t>(bin)].push_back(std::abs(free_d - t.distance_m));
      per_object.push_back({{"frame", i}, {"object", t.id}, {"hand_id", t.hand_id}, {"label", truth},
                            {"visible_px", t.mask_area_px}, {"distance_m", t.distance_m},
                            {"size_m", {t.size_m[0], t.size_m[1], t.size_m[2]}}, {"detected", true},
                            {"predicted", d.category}, {"confidence", d.confidence}, {"iou", iou.back()},
                            {"distance_error_m", std::abs(d.distance_m - t.distance_m)}});
    }
    p.Update(i + 1);
  }
  p.Finish();
  for (const auto& [t, pr] : pairs)
    if (!index.count(t)) index[t] = truth_labels.size(), truth_labels.push_back(t);
  const size_t k = truth_labels.size();
  confusion.assign(k, std::vector<int>(k, 0));
  for (const auto& [t, pr] : pairs) {
    const auto pi = index.find(pr);
    if (pi != index.end()) ++confusion[index[t]][pi->second];
  }

  const auto pct = [](double a, double b) { return b > 0 ? 100.0 * a / b : kNaN; };
  nlohmann::json j;
  j["model"] = o.model;
  j["source"] = o.source.frames > 0 ? "synthetic" : o.source.input;
  if (o.source.frames > 0) j["frames"] = o.source.frames, j["seed"] = o.source.seed, j["people"] = o.source.people;
  j["skin"] = o.source.skin;
  j["frames_evaluated"] = frames.size();
  j["held_objects"] = visible;
  j["detected"] = detected;
  j["detection_rate"] = visible ? double(detected) / visible : 0.0;
  j["false_detections"] = false_detections;
  j["accuracy_matched"] = detected ? double(correct) / detected : 0.0;
  j["accuracy_all"] = visible ? double(correct) / visible : 0.0;
  j["mean_iou"] = iou.empty() ? 0.0 : Quantile(iou, 0.5);
  j["labels"] = truth_labels;
  j["confusion"] = confusion;
  j["object_ms_per_hand"] = hands ? object_ms / hands : 0.0;
  j["per_object"] = std::move(per_object);
  std::printf("held objects %d, detected %d (%.1f %%), false detections %d, median mask IoU %.3f\n", visible, detected,
              pct(detected, visible), false_detections, iou.empty() ? 0.0 : Quantile(iou, 0.5));
  std::printf("category accuracy: %.2f %% of the detected, %.2f %% of all held objects\n", pct(correct, detected),
              pct(correct, visible));
  std::printf("%-8s %9s %9s %8s\n", "class", "precision", "recall", "support");
  j["per_class"] = nlohmann::json::array();
  for (size_t c = 0; c < k; ++c) {
    int tp = confusion[c][c], row = 0, col = 0;
    for (size_t x = 0; x < k; ++x) row += confusion[c][x], col += confusion[x][c];
    const double prec = col ? double(tp) / col : 0, rec = row ? double(tp) / row : 0;
    std::printf("%-8s %9.3f %9.3f %8d\n", truth_labels[c].c_str(), prec, rec, row);
    j["per_class"].push_back({{"label", truth_labels[c]}, {"precision", prec}, {"recall", rec}, {"support", row}});
  }
  std::printf("confusion (rows = truth, columns = predicted):\n%-8s", "");
  for (const std::string& l : truth_labels) std::printf(" %6s", l.c_str());
  std::printf("\n");
  for (size_t r = 0; r < k; ++r) {
    std::printf("%-8s", truth_labels[r].c_str());
    for (size_t c = 0; c < k; ++c) std::printf(" %6d", confusion[r][c]);
    std::printf("\n");
  }
  std::printf("distance error (m)   n   median    p90   (category-free: median    p90)\n");
  j["distance"] = nlohmann::json::array();
  for (size_t b = 0; b < bins.size(); ++b) {
    const auto& e = dist_err[b];
    const auto& e0 = dist_err_free[b];
    std::printf("%-14s %7zu %8.4f %7.4f %17.4f %7.4f\n", bins[b].c_str(), e.size(), Quantile(e, 0.5),
                Quantile(e, 0.9), Quantile(e0, 0.5), Quantile(e0, 0.9));
    j["distance"].push_back({{"bin", bins[b]}, {"n", e.size()}, {"median_m", e.empty() ? 0.0 : Quantile(e, 0.5)},
                             {"p90_m", e.empty() ? 0.0 : Quantile(e, 0.9)},
                             {"category_free_median_m", e0.empty() ? 0.0 : Quantile(e0, 0.5)},
                             {"category_free_p90_m", e0.empty() ? 0.0 : Quantile(e0, 0.9)}});
  }
  std::printf("object stage: %.3f ms per hand (%d hands, %d detections)\n", hands ? object_ms / hands : 0.0, hands,
              detections);
  if (!o.json.empty()) {
    WriteFileAtomically(o.json, [&](const fs::path& tmp) {
      std::ofstream out(tmp);
      out << j.dump(2) << "\n";
      if (!out) throw IoError("cannot write " + o.json);
    });
    Note(g, "eval objects: " + o.json);
  }
  if (!o.heatmap.empty()) {
    WriteConfusionHeatMap(o.heatmap, truth_labels, confusion);
    Note(g, "confusion heat map: " + o.heatmap);
  }
}

}  // namespace

void AddObjectCommands(CLI::App& app, const GlobalOptions& g) {
  {
    auto o = std::make_shared<TrainOptions>();
    CLI::App* cmd = TrainCommand(app)->add_subcommand(
        "objects",
        "Train the held-object classifier (HOG of mask, relative depth, normals and the colour around the object + metric size and shape, linear SVM) "
        "from synthetic held-object frames it renders (--frames N --seed S) or from a manifest of real samples "
        "(--manifest FILE.csv: depth,mask,label[,color][,depth_unit_m]). docs/objects.md.");
    AddSourceOptions(*cmd, o->source, 1);
    cmd->add_option("--manifest", o->manifest, "CSV of real samples (paths relative to its folder)")
        ->check(CLI::ExistingFile);
    cmd->add_option("--calibration", o->calibration,
                    "Manifest: preset name or calibration file of the depth camera (default: by depth size)");
    cmd->add_option("--out", o->out, "Model file (.yml or .json)")->required();
    cmd->add_option("--svm-c", o->svm_c, "Linear SVM C (<= 0: chosen by k-fold trainAuto)")->capture_default_str();
    cmd->add_option("--scalar-weight", o->scalar_weight,
                    "Weight of the metric and shape values against one standardised HOG value (1 = none)")
        ->capture_default_str()
        ->check(CLI::Range(1.0, 100.0));
    cmd->add_option("--min-overlap", o->min_overlap,
                    "Synthetic: a detection is labelled by the held object covering this fraction of it")
        ->capture_default_str();
    cmd->add_flag("--edges", o->edges, "Add the Canny-edge channel of the colour");
    cmd->add_flag("--color,!--no-color", o->color,
                  "HOG of the colour frame's grey level around the object, through the calibration (on by "
                  "default; sees parts without depth, such as a mug's handle; frames without colour get a blank "
                  "channel)");
    cmd->add_flag("--color-match,!--no-color-match", o->color_match,
                  "With --color: also HOG of the colour crop's likeness to the object's own colour, and the "
                  "object-coloured share beyond the region on each side (on by default; a handle without depth "
                  "against a background of similar grey)");
    cmd->add_option("--color-context", o->color_context, "The colour crop's side over the object crop's")
        ->check(CLI::Range(1.0, 3.0))
        ->capture_default_str();
    cmd->add_option("--color-window", o->color_window,
                    "The colour crop's window, px (a multiple of 8 in [16, 256]; 0 = the depth channels' 40)")
        ->capture_default_str();
    cmd->add_option("--dump", o->dump, "Synthetic: write a picture of each frame's detections into this folder");
    cmd->callback([o, &g] { RunTrain(*o, g); });
  }
  {
    auto o = std::make_shared<EvalOptions>();
    CLI::App* cmd = EvalCommand(app)->add_subcommand(
        "objects",
        "Evaluate held-object detection and classification on a synthetic recording (rgbdhand synth --objects "
        "held) or on frames rendered here (--frames N --seed S): detection rate, category accuracy, per-class "
        "precision / recall, confusion matrix (table and PNG), distance error by depth bin, ms per hand.");
    cmd->add_option("input", o->source.input, "Synthetic recording with groundtruth.jsonl and object masks");
    AddSourceOptions(*cmd, o->source, 2);
    cmd->add_option("--model", o->model, "Model from `rgbdhand train objects`")->required()->check(CLI::ExistingFile);
    cmd->add_option("--json", o->json, "Write the results as JSON to this file");
    cmd->add_option("--heatmap", o->heatmap, "Write the confusion matrix as a PNG heat map");
    cmd->add_option("--min-overlap", o->min_overlap,
                    "A detection matches the held object covering this fraction of it")
        ->capture_default_str();
    cmd->callback([o, &g] { RunEval(*o, g); });
  }
}

}  // namespace rgbdhand::cli
