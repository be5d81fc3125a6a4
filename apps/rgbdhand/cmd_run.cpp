// rgbdhand run: the main job (issue 8). Every frame of a recording, bag or camera through the
// pipeline; JSON lines, overlays (PNG sequence and video) and a summary report.
//
// Offline inputs run on all cores: a TBB pipeline reads frames in order, analyses them in parallel
// (the per-frame stages are stateless), tracks them in order, renders overlays in parallel and
// writes them in order. Results are byte-identical for any thread count.

#include <tbb/global_control.h>
#include <tbb/parallel_pipeline.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include <unistd.h>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "cli.h"
#include "progress.h"
#include "rgbdhand/frame_result_json.h"
#include "rgbdhand/frame_source.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/overlay.h"
#include "rgbdhand/pipeline.h"
#include "rgbdhand/pipeline_config.h"
#include "rgbdhand/synth.h"
#include "rgbdhand/tracking_eval.h"

namespace rgbdhand::cli {
namespace {

namespace fs = std::filesystem;

struct RunOptions {
  std::string input;
  int synth_frames = 0;  // > 0: a synthetic scene rendered on the fly instead of INPUT
  uint64_t synth_seed = 1;
  int synth_people = 1, synth_hands = 2;
  std::string synth_objects = "none";  // none, held, table
  bool memory = false;
  double max_memory_growth_mib = -1;  // with --memory: fail when resident memory grows more than this
  std::string camera;  // kinect1, openni2
  int device = 0;
  std::string uri;
  double timeout_s = 5;
  std::string color, calibration;
  double max_drift_ms = 20;
  std::string depth_topic, color_topic, info_topic;

  std::string config;
  std::vector<std::string> set;
  bool print_config = false;
  // Shortcuts for the most used keys.
  std::string method, gesture_model, skin, objects_model;
  bool objects = false;
  bool skeleton = false;
  bool no_tracking = false, no_pointing = false, fill_holes = false;

  std::string out;
  std::string jsonl;  // default OUT/frames.jsonl; "-" = stdout
  bool overlays = false;
  std::string video;
  int overlay_scale = 1;
  bool contour = false, tracks = false;
  int every = 1;
  int start = 0;
  int limit = -1;
  int threads = 0;
  bool overwrite = false;
};

/// A synthetic scene rendered frame by frame (nothing on disk): for soak runs and demos without data.
class SynthSource : public FrameSource {
 public:
  SynthSource(const SynthParams& params, uint64_t seed)
      : seq_(params, SmallColorKinectV2(), seed), frames_(params.frames), seed_(seed) {}
  std::string Describe() const override {
    return "synthetic scene (seed " + std::to_string(seed_) + ", " + std::to_string(frames_) + " frames rendered on the fly)";
  }
  int SizeHint() const override { return frames_; }
  const RgbdCalibration& calibration() const override { return seq_.calibration(); }
  std::optional<RgbdFrame> Next() override {
    if (next_ >= frames_) return std::nullopt;
    return Read(next_++);
  }
  bool random_access() const override { return true; }
  RgbdFrame Read(int index) const override { return seq_.Render(index).frame; }

 private:
  static RgbdCalibration SmallColorKinectV2() {
    RgbdCalibration c = PresetCalibration(CameraPreset::kKinectV2);
    c.color = ScaleIntrinsics(c.color, {480, 270});  // colour is only pictures here: keep rendering cheap
    return c;
  }
  SynthSequence seq_;
  int frames_ = 0;
  uint64_t seed_ = 1;
  int next_ = 0;
};

/// Resident memory of this process, MiB (Linux /proc/self/statm), or -1.
double ResidentMiB() {
  std::ifstream statm("/proc/self/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(statm >> pages_total >> pages_resident)) return -1;
  return pages_resident * (static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0));
}

std::unique_ptr<FrameSource> OpenSource(const RunOptions& o) {
  if (o.synth_frames > 0) {
    SynthParams p;
    p.frames = o.synth_frames;
    p.people = o.synth_people;
    p.hands_per_person = o.synth_hands;
    const std::optional<ObjectMode> objects = ObjectModeFromString(o.synth_objects);
    if (!objects) throw UsageError("--synth-objects '" + o.synth_objects + "': use none, held or table");
    p.objects = *objects;
    ThrowIfInvalid(p.Validate(), "--synth-frames");
    return std::make_unique<SynthSource>(p, o.synth_seed);
  }
  if (!o.camera.empty()) {
    CameraOptions c;
    if (o.camera == "kinect1") {
      c.kind = CameraKind::kKinect1;
    } else if (o.camera == "openni2") {
      c.kind = CameraKind::kOpenNI2;
    } else {
      throw UsageError("--camera '" + o.camera + "': known cameras are kinect1 (libfreenect) and openni2");
    }
    c.device_index = o.device;
    c.uri = o.uri;
    c.calibration = o.calibration;
    c.timeout_s = o.timeout_s;
    if (o.limit > 0) c.max_frames = o.start + o.limit * o.every;
    return OpenCameraSource(c);
  }
  if (o.input.empty()) throw UsageError("run: give an INPUT (recording folder, depth image, .bag, .oni) or --camera");
  const std::string ext = fs::path(o.input).extension().string();
  if (ext == ".bag") {
    BagOptions b;
    b.depth_topic = o.depth_topic;
    b.color_topic = o.color_topic;
    b.info_topic = o.info_topic;
    b.calibration = o.calibration;
    b.max_drift_us = static_cast<int64_t>(std::llround(o.max_drift_ms * 1000));
    return OpenBagSource(o.input, b);
  }
  if (ext == ".oni") {
    CameraOptions c;
    c.kind = CameraKind::kOpenNI2;
    c.uri = o.input;
    c.calibration = o.calibration;
    c.timeout_s = o.timeout_s;
    return OpenCameraSource(c);
  }
  RecordingOptions r;
  r.color_path = o.color;
  r.calibration = o.calibration;
  r.max_drift_us = static_cast<int64_t>(std::llround(o.max_drift_ms * 1000));
  return OpenRecordingSource(o.input, r);
}

PipelineConfig BuildConfig(const RunOptions& o) {
  PipelineConfig config = o.config.empty() ? PipelineConfig{} : LoadPipelineConfig(o.config);
  for (const std::string& s : o.set) ApplyPipelineOverride(config, s);
  if (!o.method.empty()) ApplyPipelineOverride(config, "segmentation.method=" + o.method);
  if (!o.gesture_model.empty()) config.classification.model = o.gesture_model;
  if (!o.skin.empty()) {
    ApplyPipelineOverride(config, "skin.params.method=" + o.skin);
    config.skin.enabled = true;
  }
  if (o.objects || !o.objects_model.empty()) config.objects.enabled = true;
  if (!o.objects_model.empty()) config.objects.model = o.objects_model;
  if (o.skeleton) config.skeleton.enabled = true;
  if (o.no_tracking) config.tracking.enabled = false;
  if (o.no_pointing) config.pointing.enabled = false;
  if (o.fill_holes) config.hole_filling.enabled = true;
  ThrowIfInvalid(config.Validate(), "configuration");
  return config;
}

/// Per-stage sums for the report.
struct Totals {
  int frames = 0;
  int frames_with_hands = 0;
  int hands = 0;
  int pointing = 0;
  int objects = 0;
  std::map<std::string, std::pair<int, double>> object_categories;  // category -> (count, sum of distances)
  int events = 0;
  int warnings = 0;
  int max_people = 0;
  StageTimings sum;
  void Add(const FrameResult& r) {
    ++frames;
    frames_with_hands += r.hands.empty() ? 0 : 1;
    hands += static_cast<int>(r.hands.size());
    for (const HandResult& h : r.hands) pointing += h.pointing ? 1 : 0;
    objects += static_cast<int>(r.objects.size());
    for (const ObjectResult& ob : r.objects) {
      auto& [count, distance_sum] = object_categories[ob.object.category.empty() ? "object" : ob.object.category];
      ++count;
      if (std::isfinite(ob.object.distance_m)) distance_sum += ob.object.distance_m;
    }
    events += static_cast<int>(r.events.size());
    warnings += static_cast<int>(r.warnings.size());
    max_people = std::max(max_people, static_cast<int>(r.people.size()));
    const StageTimings& t = r.timing_ms;
    sum.hole_filling += t.hole_filling;
    sum.registration += t.registration;
    sum.skin += t.skin;
    sum.people += t.people;
    sum.hands += t.hands;
    sum.features += t.features;
    sum.classification += t.classification;
    sum.pointing += t.pointing;
    sum.objects += t.objects;
    sum.tracking += t.tracking;
    sum.total += t.total;
  }
};

struct Item {
  int index = -1;                 // position in the source
  std::optional<RgbdFrame> frame;
  FrameResult result;
  cv::Mat overlay;
  std::string error;  // the input failed on this frame
};

void PrintReport(const Totals& t, double wall_s, int threads, const std::string& source, std::ostream& os) {
  auto per = [&](double ms) { return t.frames ? ms / t.frames : 0.0; };
  char line[160];
  os << "run: " << source << "\n";
  std::snprintf(line, sizeof line, "  frames %d, with hands %d, hands %d (%.2f per frame), rays %d, events %d, warnings %d\n",
                t.frames, t.frames_with_hands, t.hands, t.frames ? double(t.hands) / t.frames : 0.0, t.pointing,
                t.events, t.warnings);
  os << line;
  if (t.objects > 0) {
    os << "  objects held " << t.objects << ":";
    for (const auto& [category, count_sum] : t.object_categories) {
      std::snprintf(line, sizeof line, " %s %d (mean %.2f m)", category.c_str(), count_sum.first,
                    count_sum.first ? count_sum.second / count_sum.first : 0.0);
      os << line;
    }
    os << "\n";
  }
  std::snprintf(line, sizeof line, "  wall %.2f s on %d thread%s: %.1f frames/s (decoding and writing included)\n", wall_s,
                threads, threads == 1 ? "" : "s", wall_s > 0 ? t.frames / wall_s : 0.0);
  os << line;
  os << "  mean ms per frame by stage (one thread's time):\n";
  const std::pair<const char*, double> rows[] = {
      {"hole_filling", t.sum.hole_filling}, {"registration", t.sum.registration}, {"skin", t.sum.skin},
      {"people", t.sum.people},             {"hands", t.sum.hands},               {"features", t.sum.features},
      {"classification", t.sum.classification}, {"pointing", t.sum.pointing},   {"objects", t.sum.objects},
      {"tracking", t.sum.tracking},
      {"total", t.sum.total}};
  for (const auto& [name, ms] : rows) {
    std::snprintf(line, sizeof line, "    %-15s %8.3f\n", name, per(ms));
    os << line;
  }
}

void RunMain(const RunOptions& o, const GlobalOptions& g) {
  if (o.print_config) {
    std::cout << PipelineConfigToYaml(BuildConfig(o));
    return;
  }
  if (o.every < 1) throw UsageError("--every must be >= 1");
  const bool to_stdout = o.jsonl == "-";
  if (o.out.empty() && o.jsonl.empty()) throw UsageError("run: give --out DIR (or --jsonl FILE / --jsonl - for stdout)");
  if (o.out.empty() && o.overlays) throw UsageError("--overlays needs --out DIR");
  const PipelineConfig config = BuildConfig(o);
  Pipeline pipeline(config);
  std::unique_ptr<FrameSource> source = OpenSource(o);
  Note(g, "run: " + source->Describe());

  // Outputs.
  fs::path out_dir = o.out;
  if (!out_dir.empty()) {
    std::error_code ec;
    if (fs::exists(out_dir / "frames.jsonl", ec) && !o.overwrite) {
      throw IoError(out_dir.string() + " already holds a run (frames.jsonl); pass --overwrite to replace it");
    }
    fs::create_directories(out_dir, ec);
    if (ec) throw IoError("cannot create the output folder " + out_dir.string() + ": " + ec.message());
    if (o.overlays) fs::create_directories(out_dir / "overlays", ec);
  }
  std::optional<AtomicFile> jsonl_file;
  std::ofstream jsonl_stream;
  if (!to_stdout) {
    jsonl_file.emplace(o.jsonl.empty() ? out_dir / "frames.jsonl" : fs::path(o.jsonl));
    jsonl_stream.open(jsonl_file->tmp(), std::ios::binary);
    if (!jsonl_stream) throw IoError("cannot write " + jsonl_file->tmp().string());
  }
  std::ostream& jsonl = to_stdout ? std::cout : jsonl_stream;
  std::optional<AtomicFile> video_file;
  cv::VideoWriter video;

  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int threads = source->live() ? std::min(hw, 2) : (o.threads > 0 ? o.threads : hw);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));

  const FrameJsonOptions json_opts{.hand = {.contour = o.contour, .decimals = 3}, .timings = true, .tracks = o.tracks};
  const OverlayOptions overlay_opts{.scale = o.overlay_scale};
  const bool render = o.overlays || !o.video.empty();
  const int total = source->SizeHint();
  const bool random = source->random_access();

  Totals totals;
  std::vector<std::pair<int, double>> memory;  // (frame, resident MiB) every 500 frames with --memory
  // A fault of the input stops the run; the frames before it are kept. Reading (first stage) and
  // decoding or analysing (in parallel, reported by the in-order stage) each keep their own message.
  std::string input_fault, frame_fault;
  std::atomic<bool> stop_input{false};
  int next_index = 0;
  int emitted = 0;
  int last_frame = 0;
  int64_t last_ts = 0;
  Progress progress("run", total > 0 ? total : 0, !g.quiet && total > 0);
  const auto t_start = std::chrono::steady_clock::now();

  const int tokens = std::max(2, threads * 3);
  tbb::parallel_pipeline(
      static_cast<size_t>(tokens),
      tbb::make_filter<void, std::shared_ptr<Item>>(
          tbb::filter_mode::serial_in_order,
          [&](tbb::flow_control& fc) -> std::shared_ptr<Item> {
            if (stop_input.load() || (o.limit >= 0 && emitted >= o.limit)) {
              fc.stop();
              return nullptr;
            }
            auto item = std::make_shared<Item>();
            try {
              if (random) {
                int idx = next_index == 0 ? o.start : next_index;
                if (idx >= total) {
                  fc.stop();
                  return nullptr;
                }
                item->index = idx;
                next_index = idx + o.every;
              } else {
                // Sequential sources: skip to the next wanted frame.
                while (true) {
                  std::optional<RgbdFrame> f = source->Next();
                  if (!f) {
                    fc.stop();
                    return nullptr;
                  }
                  const int idx = f->index;
                  if (idx >= o.start && (idx - o.start) % o.every == 0) {
                    item->index = idx;
                    item->frame = std::move(f);
                    break;
                  }
                }
              }
            } catch (const Error& e) {
              input_fault = e.what();
              fc.stop();
              return nullptr;
            }
            ++emitted;
            return item;
          }) &
          tbb::make_filter<std::shared_ptr<Item>, std::shared_ptr<Item>>(
              tbb::filter_mode::parallel,
              [&](std::shared_ptr<Item> item) {
                try {
                  if (!item->frame) item->frame = source->Read(item->index);
                  item->result = pipeline.Analyze(*item->frame);
                } catch (const Error& e) {
                  item->error = e.what();
                }
                return item;
              }) &
          tbb::make_filter<std::shared_ptr<Item>, std::shared_ptr<Item>>(
              tbb::filter_mode::serial_in_order,
              [&](std::shared_ptr<Item> item) -> std::shared_ptr<Item> {
                // After a fault nothing later is written: the output ends at the last good frame.
                if (!item->error.empty() && frame_fault.empty()) {
                  frame_fault = item->error;
                  stop_input = true;
                }
                if (!frame_fault.empty()) return nullptr;
                pipeline.Track(item->result);
                for (const std::string& w : source->TakeWarnings()) Note(g, "warning: " + w);
                for (const std::string& w : item->result.warnings) Note(g, "warning: " + w);
                jsonl << FrameResultToJson(item->result, json_opts) << '\n';
                totals.Add(item->result);
                if (o.memory && totals.frames % 500 == 1) memory.emplace_back(item->result.frame, ResidentMiB());
                last_frame = item->result.frame;
                last_ts = item->result.timestamp_us;
                if (total > 0) progress.Update(item->index + 1);
                return item;
              }) &
          tbb::make_filter<std::shared_ptr<Item>, std::shared_ptr<Item>>(
              tbb::filter_mode::parallel,
              [&](std::shared_ptr<Item> item) -> std::shared_ptr<Item> {
                if (!item) return nullptr;
                if (render) {
                  item->overlay = RenderOverlay(*item->frame, item->result, overlay_opts);
                  if (o.overlays) {
                    char name[32];
                    std::snprintf(name, sizeof name, "%06d.png", item->result.frame);
                    WriteImage(out_dir / "overlays" / name, item->overlay);
                  }
                }
                item->frame.reset();  // the frame's images are no longer needed
                return item;
              }) &
          tbb::make_filter<std::shared_ptr<Item>, void>(tbb::filter_mode::serial_in_order,
                                                        [&](std::shared_ptr<Item> item) {
                                                          if (!item || o.video.empty() || item->overlay.empty()) return;
                                                          if (!video.isOpened()) {
                                                            video_file.emplace(o.video);
                                                            const std::string ext = video_file->path().extension().string();
                                                            const int fourcc = ext == ".mp4"
                                                                                   ? cv::VideoWriter::fourcc('m', 'p', '4', 'v')
                                                                                   : cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
                                                            video.open(video_file->tmp().string(), cv::CAP_ANY, fourcc, 15.0,
                                                                       item->overlay.size());
                                                            if (!video.isOpened()) {
                                                              throw IoError("cannot open a video writer for " + o.video +
                                                                            " (use .avi for MJPG or .mp4)");
                                                            }
                                                          }
                                                          video.write(item->overlay);
                                                        }));
  progress.Finish();
  const std::string fault = !frame_fault.empty() ? frame_fault : input_fault;
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();

  const std::vector<TrackEvent> final_events = pipeline.Finish(last_frame, last_ts);
  if (!final_events.empty()) jsonl << EventsToJsonLine(last_frame, last_ts, final_events) << '\n';
  totals.events += static_cast<int>(final_events.size());
  jsonl.flush();
  if (jsonl_file) {
    jsonl_stream.close();
    if (!jsonl_stream) throw IoError("writing " + jsonl_file->tmp().string() + " failed (disk full?)");
    jsonl_file->Commit();
  }
  if (video.isOpened()) {
    video.release();
    video_file->Commit();
  }
  if (!out_dir.empty()) {
    std::ostringstream report;
    PrintReport(totals, wall_s, threads, source->Describe(), report);
    nlohmann::ordered_json s;
    s["source"] = source->Describe();
    s["frames"] = totals.frames;
    s["frames_with_hands"] = totals.frames_with_hands;
    s["hands"] = totals.hands;
    s["rays"] = totals.pointing;
    s["objects"] = totals.objects;
    {
      nlohmann::ordered_json cats = nlohmann::ordered_json::object();
      for (const auto& [category, count_sum] : totals.object_categories) {
        cats[category] = {{"count", count_sum.first},
                          {"mean_distance_m", count_sum.first ? count_sum.second / count_sum.first : 0.0}};
      }
      s["object_categories"] = std::move(cats);
    }
    s["events"] = totals.events;
    s["warnings"] = totals.warnings;
    s["max_people"] = totals.max_people;
    s["threads"] = threads;
    s["wall_s"] = wall_s;
    s["frames_per_s"] = wall_s > 0 ? totals.frames / wall_s : 0.0;
    if (o.memory) {
      memory.emplace_back(last_frame, ResidentMiB());
      nlohmann::ordered_json m = nlohmann::ordered_json::array();
      for (const auto& [frame, mib] : memory) m.push_back({frame, mib});
      s["resident_mib"] = std::move(m);
      double lo = memory.front().second, hi = lo;
      for (const auto& fm : memory) lo = std::min(lo, fm.second), hi = std::max(hi, fm.second);
      report << "  resident memory: " << memory.front().second << " MiB after the first frame, " << memory.back().second
             << " MiB at the end (range " << lo << ".." << hi << " MiB over " << memory.size() << " samples)\n";
    }
    s["fault"] = fault.empty() ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(fault);
    const auto mean = [&](double ms) { return totals.frames ? ms / totals.frames : 0.0; };
    s["mean_ms"] = {{"people", mean(totals.sum.people)},     {"hands", mean(totals.sum.hands)},
                    {"features", mean(totals.sum.features)}, {"classification", mean(totals.sum.classification)},
                    {"pointing", mean(totals.sum.pointing)}, {"objects", mean(totals.sum.objects)},
                    {"tracking", mean(totals.sum.tracking)},
                    {"total", mean(totals.sum.total)}};
    WriteFileAtomically(out_dir / "summary.json", [&](const fs::path& tmp) {
      std::ofstream f(tmp);
      f << s.dump(2) << "\n";
    });
    WriteFileAtomically(out_dir / "report.txt", [&](const fs::path& tmp) {
      std::ofstream f(tmp);
      f << report.str();
    });
    WriteFileAtomically(out_dir / "config.yml", [&](const fs::path& tmp) {
      std::ofstream f(tmp);
      f << PipelineConfigToYaml(config);
    });
    if (!g.quiet) std::cerr << report.str();
    Note(g, "run: wrote " + (jsonl_file ? jsonl_file->path().string() : std::string("stdout")) +
                (o.overlays ? ", " + (out_dir / "overlays").string() + "/" : std::string()) +
                (o.video.empty() ? std::string() : ", " + o.video) + ", summary.json, report.txt, config.yml");
  }
  if (!fault.empty()) {
    throw IoError(fault + " (the " + std::to_string(totals.frames) + " frames before it were written)");
  }
  if (o.max_memory_growth_mib >= 0 && !memory.empty()) {
    // The soak check: after a warm-up of 1000 frames (allocator pools, threads, tracks) resident memory
    // must stay within the allowed growth for the rest of the run.
    auto base = std::find_if(memory.begin(), memory.end(), [](const auto& fm) { return fm.first >= 1000; });
    if (base == memory.end()) base = memory.begin();
    double peak = base->second;
    int peak_frame = base->first;
    for (auto it = base; it != memory.end(); ++it) {
      if (it->second > peak) peak = it->second, peak_frame = it->first;
    }
    std::ostringstream msg;
    msg << std::fixed << std::setprecision(1) << "resident memory " << base->second << " MiB at frame " << base->first
        << ", peak " << peak << " MiB at frame " << peak_frame << ": growth " << peak - base->second
        << " MiB (allowed " << o.max_memory_growth_mib << ")";
    if (peak - base->second > o.max_memory_growth_mib) throw CheckFailed("run: " + msg.str());
    Note(g, "run: memory flat: " + msg.str());
  }
}

// ---- eval tracking -----------------------------------------------------------------------------

struct EvalTrackingOptions {
  InputOptions in;
  std::string config;
  std::vector<std::string> set;
  std::vector<int> dropouts;  // first frames of dropouts
  int dropout_frames = 10;
  double gate_m = 0.15;
  bool json = false;
  bool verbose = false;
};

/// Per true hand, the track ids it was matched to as runs ("3x120 .x10 3x50": id 3 for 120 frames,
/// unmatched for 10, id 3 again), for --verbose.
class IdRuns {
 public:
  void Add(int truth_id, const std::string& token) {
    auto& runs = runs_[truth_id];
    if (!runs.empty() && runs.back().first == token) {
      ++runs.back().second;
    } else {
      runs.emplace_back(token, 1);
    }
  }
  void Print(std::ostream& os) const {
    for (const auto& [id, runs] : runs_) {
      os << "  hand " << id << ":";
      for (const auto& [token, n] : runs) os << " " << token << "x" << n;
      os << "\n";
    }
  }

 private:
  std::map<int, std::vector<std::pair<std::string, int>>> runs_;
};

void EvalTrackingMain(const EvalTrackingOptions& o, const GlobalOptions& g) {
  PipelineConfig config = o.config.empty() ? PipelineConfig{} : LoadPipelineConfig(o.config);
  for (const std::string& s : o.set) ApplyPipelineOverride(config, s);
  config.tracking.enabled = true;
  Pipeline pipeline(config);
  const RecordingReader reader = OpenInput(o.in);
  if (!reader.info().has_ground_truth) throw IoError(o.in.input + " has no groundtruth.jsonl to score against");
  TrackingEvaluator eval({.gate_m = o.gate_m, .dropout_min_frames = std::max(1, o.dropout_frames)});
  Progress progress("eval tracking", reader.size(), !g.quiet);
  int dropped = 0;
  IdRuns runs;
  for (int i = 0; i < reader.size(); ++i) {
    progress.Update(i);
    RgbdFrame frame = reader.Read(i);
    bool drop = false;
    for (const int d : o.dropouts) drop |= i >= d && i < d + o.dropout_frames;
    if (drop) {
      frame.depth.setTo(0);  // a dropped frame: the camera delivered nothing usable
      ++dropped;
    }
    FrameResult r = pipeline.Process(frame);
    const auto line = reader.GroundTruth(i);
    if (!line) continue;
    std::vector<TrackerDetection> detections;
    for (const HandResult& h : r.hands) detections.push_back(DetectionFromHand(h.hand));
    TrackingEvalFrame f;
    f.frame = i;
    f.truth = MarkObserved(TruthHands(GroundTruthFromJson(*line)), detections, o.gate_m);
    for (const TrackState& t : r.tracks) {
      if (t.confirmed) f.tracks.push_back({.track_id = t.id, .position_m = t.position_m});
    }
    if (o.verbose) {
      for (const TruthHandPosition& h : f.truth) {
        // The nearest reported track within the gate ("." none, "-" the hand was not observed).
        std::string token = h.observed ? "." : "-";
        double best = o.gate_m;
        for (const TrackPosition& t : f.tracks) {
          const double d = cv::norm(t.position_m - h.position_m);
          if (d < best) {
            best = d;
            token = std::to_string(t.track_id);
          }
        }
        runs.Add(h.id, token);
      }
    }
    eval.Add(f);
  }
  progress.Finish();
  const TrackingEvalSummary s = eval.Summary();
  if (o.json) {
    nlohmann::ordered_json j;
    j["input"] = o.in.input;
    j["frames"] = s.frames;
    j["dropped_frames"] = dropped;
    j["truth_hand_frames"] = s.truth_hand_frames;
    j["matched"] = s.matched;
    j["misses"] = s.misses;
    j["false_tracks"] = s.false_tracks;
    j["id_switches"] = s.id_switches;
    j["id_changes_after_loss"] = s.id_changes_after_loss;
    j["fragmentations"] = s.fragmentations;
    j["dropouts"] = s.dropouts;
    j["recovered"] = s.recovered;
    j["mota"] = s.mota;
    j["motp_m"] = s.motp_m;
    j["distinct_truth_hands"] = s.distinct_truth_hands;
    j["distinct_track_ids"] = s.distinct_track_ids;
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << "eval tracking: " << o.in.input << " (" << dropped << " frames dropped)\n" << ToTable(s);
  }
  if (o.verbose) {
    std::cout << "track ids per true hand (id x frames; '.' unmatched, '-' not observed):\n";
    runs.Print(std::cout);
  }
}

}  // namespace

void AddRunCommands(CLI::App& app, const GlobalOptions& g) {
  auto o = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand(
      "run", "The main job: every hand of every frame of a recording, bag or camera, as JSON lines and pictures");
  cmd->footer(
      "Each frame goes through hole filling, registration, skin detection, segmentation, fingertips, gesture,\n"
      "pointing and tracking (each stage switchable in the configuration). Output in --out DIR:\n"
      "  frames.jsonl   one JSON object per frame (schema in docs/run.md): people, hands (track id, box,\n"
      "                 palm centre in pixels and metres, fingertips, gesture, pointing ray and hit), events\n"
      "                 (gesture_start, gesture_end, point_at, track_start, track_end), timing_ms\n"
      "  overlays/      with --overlays: one PNG per frame, the picture beside the depth in a colour map\n"
      "  summary.json, report.txt (frames, hands, per-stage mean times), config.yml (the configuration used)\n"
      "Inputs: a recording folder (TUM layout, colour/depth pairs), one depth image, a ROS 1 bag (.bag),\n"
      "an OpenNI2 recording (.oni), or a live camera (--camera kinect1|openni2).\n"
      "Configuration: rgbdhand run --print-config > my.yml; edit; rgbdhand run IN --out OUT --config my.yml.\n"
      "Single keys: --set segmentation.sphere.radius_m=0.12 (repeatable).\n"
      "Example: rgbdhand run build/demo/scene --out build/demo/run --overlays --video build/demo/run/overlay.avi\n" +
      std::string("This build reads: recordings, ROS bags ") + (BagSupportAvailable() ? "yes" : "no") +
      ", Kinect v1 " + (CameraSupportAvailable(CameraKind::kKinect1) ? "yes" : "no") + ", OpenNI2 " +
      (CameraSupportAvailable(CameraKind::kOpenNI2) ? "yes" : "no") + " (docs/inputs.md).");
  cmd->add_option("INPUT", o->input, "Recording folder, depth image, .bag or .oni file (or use --camera / --synth-frames)");
  cmd->add_option("--synth-frames", o->synth_frames,
                  "Instead of INPUT: a synthetic Kinect v2 scene of N frames rendered on the fly (soak runs, demos)")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--synth-seed", o->synth_seed, "Seed of the synthetic scene")->default_val(1);
  cmd->add_option("--synth-people", o->synth_people, "People in the synthetic scene: 1 to 6")->default_val(1)->check(CLI::Range(1, 6));
  cmd->add_option("--synth-objects", o->synth_objects,
                  "Objects in the synthetic scene: none, held (each person's first hand holds a cup, box, mug, book, "
                  "bottle or bowl) or table")
      ->default_val("none");
  cmd->add_option("--synth-hands", o->synth_hands, "Raised hands per synthetic person: 1 or 2")->default_val(2)->check(CLI::Range(1, 2));
  cmd->add_flag("--memory", o->memory, "Sample the resident memory every 500 frames into summary.json and the report");
  cmd->add_option("--max-memory-growth", o->max_memory_growth_mib,
                  "With --memory: exit with status 4 when resident memory grows by more than this many MiB after "
                  "the first 1000 frames (a soak test: make soak)")
      ->check(CLI::Range(0.0, 1e6));
  cmd->add_option("--camera", o->camera, "Live camera instead of INPUT: kinect1 (libfreenect) or openni2");
  cmd->add_option("--device", o->device, "Camera index")->default_val(0);
  cmd->add_option("--uri", o->uri, "OpenNI2 device URI");
  cmd->add_option("--timeout-s", o->timeout_s, "Give up when a camera sends no frame for this long")
      ->default_val(5.0)
      ->check(CLI::Range(0.1, 600.0));
  cmd->add_option("--color", o->color, "Colour image for a single depth-image INPUT");
  cmd->add_option("--calibration", o->calibration, "Calibration YAML file or preset (default: the input's own)");
  cmd->add_option("--max-drift-ms", o->max_drift_ms, "Largest colour/depth timestamp difference paired, ms")
      ->default_val(20.0)
      ->check(CLI::Range(0.0, 10000.0));
  cmd->add_option("--depth-topic", o->depth_topic, "Bag: depth image topic (default: the only depth topic)");
  cmd->add_option("--color-topic", o->color_topic, "Bag: colour image topic (default: the only one; 'none' = depth only)");
  cmd->add_option("--info-topic", o->info_topic, "Bag: CameraInfo topic (default: the one beside the depth topic)");
  cmd->add_option("--config", o->config, "Pipeline configuration YAML (see --print-config)");
  cmd->add_option("--set", o->set, "Override one key: KEY=VALUE, e.g. pointing.plane=none (repeatable)");
  cmd->add_flag("--print-config", o->print_config,
                "Print the whole configuration (every key with its value after --config/--set) and exit");
  cmd->add_option("--method", o->method, "Shortcut: segmentation.method (band, rect, sphere, grow, sphere-grow)");
  cmd->add_option("--gesture-model", o->gesture_model, "Shortcut: classification.model (a `train gestures` model)");
  cmd->add_flag("--objects", o->objects,
                "Shortcut: objects.enabled=true (objects held in a hand: region, centre, distance; named with "
                "--objects-model)");
  cmd->add_option("--objects-model", o->objects_model,
                  "Shortcut: objects.enabled=true, objects.model=FILE (a `train objects` model): names each held object");
  cmd->add_option("--skin", o->skin, "Shortcut: skin detection on with this method (hsv, ycbcr, fix, fixhue, ...)");
  cmd->add_flag("--skeleton", o->skeleton,
                "Shortcut: skeleton.enabled=true (upper-body joints per person; hands tied to people, sides and "
                "arms; docs/skeleton.md)");
  cmd->add_flag("--no-tracking", o->no_tracking, "Shortcut: tracking.enabled=false (ids are per frame)");
  cmd->add_flag("--no-pointing", o->no_pointing, "Shortcut: pointing.enabled=false");
  cmd->add_flag("--fill-holes", o->fill_holes, "Shortcut: hole_filling.enabled=true");
  cmd->add_option("--out", o->out, "Output folder");
  cmd->add_option("--jsonl", o->jsonl, "JSON lines file (default OUT/frames.jsonl; '-' = stdout)");
  cmd->add_flag("--overlays", o->overlays, "Write OUT/overlays/NNNNNN.png");
  cmd->add_option("--video", o->video, "Write the overlays as a video (.avi: MJPG, .mp4: mp4v)");
  cmd->add_option("--overlay-scale", o->overlay_scale, "Upscale overlays 1..4")->default_val(1)->check(CLI::Range(1, 4));
  cmd->add_flag("--contour", o->contour, "Include each hand's contour points in the JSON");
  cmd->add_flag("--tracks", o->tracks, "Include every live track (also coasting ones) in the JSON");
  cmd->add_option("--every", o->every, "Process one frame in N (the surveillance thesis used 100)")
      ->default_val(1)
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--start", o->start, "First frame")->default_val(0)->check(CLI::NonNegativeNumber);
  cmd->add_option("--limit", o->limit, "Process at most N frames (-1 = all)")->default_val(-1);
  cmd->add_option("--threads", o->threads, "Threads for offline inputs (0 = all cores)")->default_val(0)->check(CLI::Range(0, 256));
  cmd->add_flag("--overwrite", o->overwrite, "Replace an earlier run in --out");
  cmd->callback([o, &g] { RunMain(*o, g); });

  auto e = std::make_shared<EvalTrackingOptions>();
  CLI::App* ev = EvalCommand(app)->add_subcommand(
      "tracking", "Track ids against the ground truth of a synthetic recording (id switches, dropout recovery)");
  ev->footer(
      "Runs the pipeline over every frame and scores the confirmed tracks against the true palm centres\n"
      "(CLEAR-MOT style: misses, false tracks, id switches, fragmentations, MOTA, MOTP). --dropout F blanks\n"
      "the depth of frames F..F+N-1 (N = --dropout-frames) to test that ids survive a dropout.\n"
      "Example: rgbdhand synth --out T --frames 300 --people 2 --hands 2 --seed 5 &&\n"
      "         rgbdhand eval tracking T --dropout 150");
  AddInputOptions(*ev, e->in);
  ev->add_option("--config", e->config, "Pipeline configuration YAML");
  ev->add_option("--set", e->set, "Override one configuration key (KEY=VALUE)");
  ev->add_option("--dropout", e->dropouts, "First frame of a simulated dropout (repeatable)");
  ev->add_option("--dropout-frames", e->dropout_frames, "Frames per dropout")->default_val(10)->check(CLI::Range(1, 10000));
  ev->add_option("--gate-m", e->gate_m, "Largest truth-to-track distance of a match, metres")
      ->default_val(0.15)
      ->check(CLI::Range(0.001, 2.0));
  ev->add_flag("--json", e->json, "Print JSON");
  ev->add_flag("--verbose", e->verbose, "List, per true hand, the track ids it was matched to over time");
  ev->callback([e, &g] { EvalTrackingMain(*e, g); });
}

}  // namespace rgbdhand::cli
