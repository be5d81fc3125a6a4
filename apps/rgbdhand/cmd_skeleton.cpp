// rgbdhand eval skeleton (issue 11; docs/skeleton.md): upper-body skeletons against the synthetic
// joints, people found, hands tied to the right person and side, ms per person.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli.h"
#include "progress.h"
#include "rgbdhand/camera.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/pipeline_config.h"
#include "rgbdhand/segmentation.h"
#include "rgbdhand/skeleton.h"
#include "rgbdhand/skeleton_eval.h"
#include "rgbdhand/skeleton_io.h"
#include "rgbdhand/synth.h"

namespace rgbdhand::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct EvalOptions {
  std::string input;           // a synthetic recording (rgbdhand synth), or
  int frames = 0;              // > 0: render this many frames
  uint64_t seed = 5;
  std::string people = "1,2,3,4,5,6";  // people per synthetic sequence, cycled
  int hands = 2;               // raised hands per person
  int frame_step = 5;
  int every = 1;
  std::string config;          // pipeline config: its segmentation and skeleton sections
  std::string upper_body;      // overrides skeleton.params.upper_body
  std::string json;
  SkeletonEvalParams eval;
};

std::vector<int> ParsePeopleList(const std::string& text) {
  std::vector<int> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) {
    int n = 0;
    if (std::sscanf(item.c_str(), "%d", &n) != 1 || n < 1 || n > 6)
      throw UsageError("--people: expected a comma list of counts 1..6 such as 1,2,6 (got '" + text + "')");
    out.push_back(n);
  }
  if (out.empty()) throw UsageError("--people: give at least one count 1..6");
  return out;
}

cv::Mat IdMask(const fs::path& folder, const std::string& rel, const std::string& what, cv::Size size) {
  if (rel.empty()) throw IoError("ground truth of " + folder.string() + " names no " + what);
  cv::Mat m = ReadImage(folder / rel, what);
  if (m.channels() > 1) cv::extractChannel(m, m, 0);
  if (m.depth() != CV_8U) m.convertTo(m, CV_8U);
  if (m.size() != size) throw IoError(what + " " + (folder / rel).string() + " is not at the depth size");
  return m;
}

void RunEval(const EvalOptions& o, const GlobalOptions& g) {
  PipelineConfig config = o.config.empty() ? PipelineConfig{} : LoadPipelineConfig(o.config);
  SkeletonParams sp = config.skeleton.params;
  if (!o.upper_body.empty()) {
    const std::optional<UpperBodySource> u = UpperBodySourceFromString(o.upper_body);
    if (!u) throw UsageError("--upper-body '" + o.upper_body + "': use off, depth or color");
    sp.upper_body = *u;
  }
  ThrowIfInvalid(sp.Validate(), "skeleton params");
  std::shared_ptr<UpperBodyDetector> detector;
  if (sp.upper_body != UpperBodySource::kOff) detector = LoadHaarUpperBodyDetector(config.skeleton.cascade);
  const HandSegmenter segmenter(config.segmentation);
  const SkeletonEstimator estimator(sp, detector);
  SkeletonEvaluator evaluator(o.eval);

  // Frames: rendered sequences (kSequence used frames each, one seed per sequence, the people count
  // cycling through --people), or a recording with ground truth.
  constexpr int kSequence = 20;
  std::vector<SynthSequence> sequences;
  std::optional<RecordingReader> reader;
  int total = 0;
  if (o.frames > 0) {
    const std::vector<int> counts = ParsePeopleList(o.people);
    for (int first = 0, k = 0; first < o.frames; first += kSequence, ++k) {
      SynthParams p;
      p.frames = kSequence * o.frame_step;
      p.people = counts[static_cast<size_t>(k) % counts.size()];
      p.hands_per_person = o.hands;
      ThrowIfInvalid(p.Validate(), "synthetic scenes");
      sequences.emplace_back(p, PresetCalibration(CameraPreset::kKinectV2), o.seed * 1000003ULL + static_cast<uint64_t>(k));
    }
    total = o.frames;
  } else {
    if (o.input.empty()) throw UsageError("eval skeleton: give an INPUT recording (rgbdhand synth) or --frames N");
    reader.emplace(RecordingReader::Open(o.input));
    if (!reader->info().has_ground_truth)
      throw UsageError("eval skeleton: " + o.input + " has no groundtruth.jsonl (rgbdhand synth writes one)");
    total = reader->size();
  }

  Progress progress("eval skeleton", total, !g.quiet);
  int evaluated = 0;
  for (int i = 0; i < total; i += o.every) {
    RgbdFrame frame;
    FrameGroundTruth truth;
    cv::Mat person_mask, hand_mask;
    if (!sequences.empty()) {
      SynthFrame f = sequences[static_cast<size_t>(i / kSequence)].Render((i % kSequence) * o.frame_step);
      frame = std::move(f.frame);
      truth = std::move(f.ground_truth);
      person_mask = f.person_mask;
      hand_mask = f.hand_mask;
    } else {
      frame = reader->Read(i);
      truth = GroundTruthFromJson(reader->GroundTruth(i).value_or("{}"));
      person_mask = IdMask(o.input, truth.person_mask, "person mask", frame.depth.size());
      hand_mask = IdMask(o.input, truth.hand_mask, "hand mask", frame.depth.size());
    }
    const SegmentationResult seg = segmenter.Segment(frame);
    const auto t0 = Clock::now();
    const SkeletonResult sk = estimator.Estimate(frame, seg);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    evaluator.Add(truth, person_mask, hand_mask, seg, sk, ms);
    ++evaluated;
    progress.Update(i + 1);
  }
  progress.Finish();
  const SkeletonEvalReport r = evaluator.Report();

  const auto pct = [](double a, double b) { return b > 0 ? 100.0 * a / b : 0.0; };
  nlohmann::ordered_json j;
  j["source"] = o.frames > 0 ? "synthetic" : o.input;
  if (o.frames > 0) j["frames"] = o.frames, j["seed"] = o.seed, j["people"] = o.people;
  j["upper_body"] = ToString(sp.upper_body);
  j["frames_evaluated"] = evaluated;
  j["people_truth"] = r.people_truth;
  j["people_found"] = r.people_found;
  j["people_found_rate"] = r.people_found_rate();
  j["people_false"] = r.people_false;
  std::printf("people found %d of %d (%.1f %%), false %d\n", r.people_found, r.people_truth,
              pct(r.people_found, r.people_truth), r.people_false);
  std::printf("  by people in the frame:");
  j["people_found_by_count"] = nlohmann::ordered_json::object();
  for (int n = 1; n <= 6; ++n) {
    const int t = r.people_truth_by_count[static_cast<size_t>(n)];
    if (t == 0) continue;
    const int f = r.people_found_by_count[static_cast<size_t>(n)];
    std::printf("  %d: %.1f %%", n, pct(f, t));
    j["people_found_by_count"][std::to_string(n)] = {{"truth", t}, {"found", f}};
  }
  std::printf("\n%-15s %8s %8s %10s %8s %8s\n", "joint", "visible", "found", "median cm", "p90 cm", "target");
  j["joints"] = nlohmann::ordered_json::object();
  for (BodyJoint joint : AllBodyJoints()) {
    const JointErrorStats& s = r.joints[static_cast<size_t>(joint)];
    const bool elbow = joint == BodyJoint::kLeftElbow || joint == BodyJoint::kRightElbow;
    const bool targeted = elbow || joint == BodyJoint::kHead || joint == BodyJoint::kLeftShoulder ||
                          joint == BodyJoint::kRightShoulder || joint == BodyJoint::kLeftHand ||
                          joint == BodyJoint::kRightHand;
    const double target_cm = elbow ? 8.0 : 5.0;
    std::string mark = "-";
    if (targeted) mark = (s.found > 0 && 100 * s.median_m <= target_cm) ? "<= " : "> ";
    if (targeted) mark += std::to_string(static_cast<int>(target_cm));
    std::printf("%-15s %8d %7.1f%% %10.2f %8.2f %8s\n", ToString(joint).c_str(), s.visible, pct(s.found, s.visible),
                100 * s.median_m, 100 * s.p90_m, mark.c_str());
    j["joints"][ToString(joint)] = {{"visible", s.visible}, {"found", s.found}, {"median_m", s.median_m},
                                    {"p90_m", s.p90_m}, {"mean_m", s.mean_m}};
  }
  std::printf("hands: %d true, %d segmented and matched; right person %.2f %%, right side %.2f %%\n", r.hands_truth,
              r.hands_matched, pct(r.hands_right_person, r.hands_matched), pct(r.hands_right_side, r.hands_matched));
  std::printf("arm direction (elbow to hand): %d hands, median error %.1f deg\n", r.hands_with_arm,
              r.arm_direction_median_deg);
  std::printf("skeleton: %.3f ms per person (median), %.3f ms (p90)\n", r.ms_per_person_median, r.ms_per_person_p90);
  j["hands"] = {{"truth", r.hands_truth}, {"matched", r.hands_matched}, {"right_person", r.hands_right_person},
                {"right_side", r.hands_right_side}, {"right_person_rate", r.hands_right_person_rate()},
                {"with_arm", r.hands_with_arm}, {"arm_direction_median_deg", r.arm_direction_median_deg}};
  j["ms_per_person_median"] = r.ms_per_person_median;
  j["ms_per_person_p90"] = r.ms_per_person_p90;
  if (!o.json.empty()) {
    WriteFileAtomically(o.json, [&](const fs::path& tmp) {
      std::ofstream out(tmp);
      out << j.dump(2) << "\n";
      if (!out) throw IoError("cannot write " + o.json);
    });
    Note(g, "eval skeleton: " + o.json);
  }
}

}  // namespace

void AddSkeletonCommands(CLI::App& app, const GlobalOptions& g) {
  auto o = std::make_shared<EvalOptions>();
  CLI::App* cmd = EvalCommand(app)->add_subcommand(
      "skeleton",
      "Evaluate upper-body skeletons (docs/skeleton.md) on a synthetic recording (rgbdhand synth) or on frames "
      "rendered here (--frames N: Kinect v2, noise on, sequences of 20 frames cycling through --people): people "
      "found, per-joint 3D error (median, p90) against the issue's targets, hands tied to the right person and "
      "side, arm-direction error, ms per person.");
  cmd->add_option("input", o->input, "Synthetic recording with groundtruth.jsonl, person and hand masks");
  cmd->add_option("--frames", o->frames, "Render this many synthetic frames instead")->check(CLI::Range(1, 1000000));
  cmd->add_option("--seed", o->seed, "Seed of the synthetic frames")->capture_default_str();
  cmd->add_option("--people", o->people, "People per synthetic sequence, a comma list of 1..6, cycled")
      ->capture_default_str();
  cmd->add_option("--hands", o->hands, "Raised hands per synthetic person (1 or 2)")
      ->check(CLI::Range(1, 2))
      ->capture_default_str();
  cmd->add_option("--frame-step", o->frame_step, "Use every this-th frame of each rendered sequence")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cmd->add_option("--every", o->every, "Evaluate one frame in N")->check(CLI::Range(1, 1000000))->capture_default_str();
  cmd->add_option("--config", o->config, "Pipeline config (its segmentation and skeleton sections are used)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--upper-body", o->upper_body, "Override skeleton.params.upper_body: off, depth or color");
  cmd->add_option("--json", o->json, "Write the results as JSON to this file");
  cmd->add_option("--min-person-iou", o->eval.min_person_iou, "A found person matches a true one at this mask IoU")
      ->capture_default_str();
  cmd->callback([o, &g] { RunEval(*o, g); });
}

}  // namespace rgbdhand::cli
