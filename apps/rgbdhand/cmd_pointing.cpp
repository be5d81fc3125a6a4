// eval pointing (issue 7): the three pointing methods against the ground-truth rays of a synthetic
// recording, through the segmenter (issue 5).

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "progress.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/pointing.h"
#include "rgbdhand/segmentation.h"

namespace rgbdhand::cli {
namespace {

struct EvalPointingOptions {
  InputOptions in;
  std::string method = "all";
  bool json = false;
  double verbose_deg = -1;  ///< < 0: off; else list every ray with a larger error.
  double match_m = 0.06;
  int every = 1;
  bool no_color = false;  ///< Depth only: the finger method's colour refinement off.
};

/// Distance bins (the true fingertip's depth, m) of the per-distance table.
constexpr std::array<double, 6> kBinEdgesM = {0, 1.5, 2.0, 2.5, 3.0, 1e9};

struct DistanceBin {
  int rays = 0, end_correct = 0;
  std::vector<double> angle_deg;
};

struct MethodStats {
  PointingMethod method;
  std::array<DistanceBin, kBinEdgesM.size() - 1> bins{};
  int rays = 0;       ///< Ground-truth rays of segmented hands.
  int found = 0;      ///< Rays the method gave.
  int end_correct = 0;  ///< Within 90 degrees of the truth (the fingertip end, not the wrist end).
  int color_refined = 0;  ///< Rays refined in the colour frame (finger).
  std::vector<double> angle_deg;
  std::vector<double> hit1_m, hit2_m;  ///< Hit-point errors on planes 1 and 2 m along the true ray
                                       ///< (rays that meet the plane: the others point away from it).
  double total_ms = 0;
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

/// Where a ray meets the plane perpendicular to the true ray at `distance_m` from its origin.
std::optional<cv::Point3d> HitOnTruthPlane(const PointingEstimate& e, const PointingRay& truth, double distance_m) {
  const cv::Vec3d n = truth.direction / cv::norm(truth.direction);
  const cv::Point3d o(truth.origin_m);
  const cv::Point3d p = o + cv::Point3d(n) * distance_m;
  return IntersectRayPlane(e.origin_m, e.direction, Plane{n, n.dot(cv::Vec3d(p.x, p.y, p.z)), 0});
}

void RunEvalPointing(const EvalPointingOptions& o, const GlobalOptions& g) {
  if (o.every < 1) throw UsageError("--every must be >= 1 (got " + std::to_string(o.every) + ")");
  if (!(o.match_m > 0)) throw UsageError("--match-m must be > 0");
  std::vector<PointingMethod> methods;
  if (o.method == "all") {
    methods = {PointingMethod::kExtremityCount, PointingMethod::kProjectionHistogram, PointingMethod::kFingerLine};
  } else if (auto m = PointingMethodFromString(o.method)) {
    methods = {*m};
  } else {
    std::string names;
    for (const auto& n : PointingMethodNames()) names += " " + n;
    throw UsageError("unknown pointing method '" + o.method + "' (known: all" + names + ")");
  }
  const RecordingReader reader = OpenInput(o.in);
  if (!reader.info().has_ground_truth) {
    throw IoError("eval pointing: " + o.in.input + " has no groundtruth.jsonl (make one with rgbdhand synth)");
  }
  const HandSegmenter segmenter;
  std::vector<MethodStats> stats;
  for (PointingMethod m : methods) stats.push_back({m});
  int gt_rays = 0, segmented = 0, frames = 0, color_frames = 0;
  double segment_ms = 0;
  Progress progress("eval pointing", reader.size(), !g.quiet);
  for (int i = 0; i < reader.size(); i += o.every) {
    progress.Update(i);
    const RgbdFrame frame = reader.Read(i);
    const auto line = reader.GroundTruth(i);
    if (!line) continue;
    const FrameGroundTruth gt = GroundTruthFromJson(*line);
    ++frames;
    const auto t0 = std::chrono::steady_clock::now();
    const SegmentationResult seg = segmenter.Segment(frame);
    segment_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    // As `run` does: colour of another size than the calibration's is not used.
    const PointingColor color = o.no_color ? PointingColor{} : PointingColorOf(frame);
    if (!color.image.empty()) ++color_frames;
    for (const HandGroundTruth& h : gt.hands) {
      if (!h.pointing_ray || h.in_transition) continue;
      ++gt_rays;
      // The segmented hand whose palm centre is nearest the true one, within --match-m.
      const cv::Point3d truth_palm(h.palm_center_m[0], h.palm_center_m[1], h.palm_center_m[2]);
      const HandObservation* hand = nullptr;
      double best = o.match_m;
      for (const HandObservation& s : seg.hands) {
        if (!s.metric) continue;
        const double d = cv::norm(s.palm_center_m - truth_palm);
        if (d < best) {
          best = d;
          hand = &s;
        }
      }
      if (!hand) continue;
      ++segmented;
      size_t bin = 0;
      while (bin + 2 < kBinEdgesM.size() && h.pointing_ray->origin_m[2] >= kBinEdgesM[bin + 1]) ++bin;
      for (MethodStats& st : stats) {
        ++st.rays;
        ++st.bins[bin].rays;
        const auto t1 = std::chrono::steady_clock::now();
        const PointingEstimate e = EstimatePointing(*hand, frame.depth, frame.depth_unit_m, frame.calibration.depth,
                                                    {.method = st.method}, color);
        st.total_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
        if (!e.found) continue;
        ++st.found;
        st.color_refined += e.color_refined ? 1 : 0;
        const double angle = AngleBetweenDeg(e.direction, h.pointing_ray->direction);
        st.angle_deg.push_back(angle);
        st.bins[bin].angle_deg.push_back(angle);
        if (angle < 90) ++st.end_correct;
        if (angle < 90) ++st.bins[bin].end_correct;
        if (o.verbose_deg >= 0 && angle > o.verbose_deg) {
          const auto& tip = h.fingertips[size_t(Finger::kIndex)].pixel;
          std::fprintf(stderr, "frame %d hand %d %-9s %6.1f deg  tip estimated (%.0f, %.0f) true (%.0f, %.0f)  palm (%.0f, %.0f)%s\n",
                       i, h.id, ToString(st.method).c_str(), angle, e.tip_px.x, e.tip_px.y, tip.col, tip.row,
                       h.palm_center_px.col, h.palm_center_px.row, angle >= 90 ? "  wrong end" : "");
        }
        for (const double d : {1.0, 2.0}) {
          const auto hit = HitOnTruthPlane(e, *h.pointing_ray, d);
          const cv::Point3d true_hit = cv::Point3d(h.pointing_ray->origin_m) +
                                       cv::Point3d(h.pointing_ray->direction / cv::norm(h.pointing_ray->direction)) * d;
          if (hit) (d == 1.0 ? st.hit1_m : st.hit2_m).push_back(cv::norm(*hit - true_hit));
        }
      }
    }
  }
  progress.Finish();
  if (o.json) {
    nlohmann::json j;
    j["input"] = o.in.input;
    j["frames"] = frames;
    j["ground_truth_rays"] = gt_rays;
    j["segmented"] = segmented;
    j["color_frames"] = color_frames;
    for (const MethodStats& st : stats) {
      nlohmann::json m;
      m["method"] = ToString(st.method);
      m["rays"] = st.rays;
      m["found"] = st.found;
      m["color_refined"] = st.color_refined;
      m["end_correct"] = st.rays ? double(st.end_correct) / st.rays : 0.0;
      m["median_angle_deg"] = Percentile(st.angle_deg, 0.5);
      m["p90_angle_deg"] = Percentile(st.angle_deg, 0.9);
      m["median_hit_error_1m_m"] = Percentile(st.hit1_m, 0.5);
      m["median_hit_error_2m_m"] = Percentile(st.hit2_m, 0.5);
      m["ms_per_hand"] = st.rays ? st.total_ms / st.rays : 0.0;
      for (size_t b = 0; b < st.bins.size(); ++b) {
        const DistanceBin& bin = st.bins[b];
        if (!bin.rays) continue;
        m["by_distance"].push_back({{"from_m", kBinEdgesM[b]},
                                    {"to_m", b + 2 < kBinEdgesM.size() ? nlohmann::json(kBinEdgesM[b + 1]) : nlohmann::json()},
                                    {"rays", bin.rays},
                                    {"end_correct", double(bin.end_correct) / bin.rays},
                                    {"median_angle_deg", Percentile(bin.angle_deg, 0.5)},
                                    {"p90_angle_deg", Percentile(bin.angle_deg, 0.9)}});
      }
      j["methods"].push_back(m);
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::printf("pointing evaluation on %s: %d frames, %d ground-truth rays (index finger, not in transition),\n"
              "%d of them on a segmented hand (palm centre within %.0f mm); segmentation %.2f ms/frame\n",
              o.in.input.c_str(), frames, gt_rays, segmented, o.match_m * 1000, frames ? segment_ms / frames : 0.0);
  std::printf("%-10s %6s %6s %9s %10s %10s %12s %12s %9s\n", "method", "rays", "found", "end-ok", "median-deg",
              "p90-deg", "hit@1m-mm", "hit@2m-mm", "ms/hand");
  for (const MethodStats& st : stats) {
    std::printf("%-10s %6d %6d %8.1f%% %10.2f %10.2f %12.1f %12.1f %9.3f\n", ToString(st.method).c_str(), st.rays,
                st.found, st.rays ? 100.0 * st.end_correct / st.rays : 0.0, Percentile(st.angle_deg, 0.5),
                Percentile(st.angle_deg, 0.9), Percentile(st.hit1_m, 0.5) * 1000, Percentile(st.hit2_m, 0.5) * 1000,
                st.rays ? st.total_ms / st.rays : 0.0);
  }
  std::printf("end-ok counts rays the method did not give as wrong; hit errors are medians, over the rays\n"
              "that meet it, on a plane perpendicular to the true ray at 1 m and 2 m from its origin.\n");
  for (const MethodStats& st : stats) {
    if (st.method != PointingMethod::kFingerLine) continue;
    std::printf("finger: %d of %d rays refined in colour (%d of %d frames had colour%s)\n", st.color_refined, st.found,
                color_frames, frames, o.no_color ? "; --no-color" : "");
  }
  std::printf("\nby the fingertip's distance from the camera (end-ok, median / p90 degrees):\n%-10s", "method");
  for (size_t b = 0; b + 1 < kBinEdgesM.size(); ++b) {
    char label[32];
    if (b + 2 < kBinEdgesM.size()) {
      std::snprintf(label, sizeof label, "%.1f-%.1f m", kBinEdgesM[b], kBinEdgesM[b + 1]);
    } else {
      std::snprintf(label, sizeof label, ">= %.1f m", kBinEdgesM[b]);
    }
    std::printf(" %22s", label);
  }
  std::printf("\n%-10s", "rays");
  for (const DistanceBin& bin : stats.front().bins) std::printf(" %22d", bin.rays);
  std::printf("\n");
  for (const MethodStats& st : stats) {
    std::printf("%-10s", ToString(st.method).c_str());
    for (const DistanceBin& bin : st.bins) {
      if (!bin.rays) {
        std::printf(" %22s", "-");
        continue;
      }
      char cell[64];
      std::snprintf(cell, sizeof cell, "%.1f%% %.1f / %.1f", 100.0 * bin.end_correct / bin.rays,
                    Percentile(bin.angle_deg, 0.5), Percentile(bin.angle_deg, 0.9));
      std::printf(" %22s", cell);
    }
    std::printf("\n");
  }
}

}  // namespace

void AddPointingCommands(CLI::App& app, const GlobalOptions& g) {
  auto o = std::make_shared<EvalPointingOptions>();
  CLI::App* cmd = EvalCommand(app)->add_subcommand(
      "pointing", "Pointing rays of the three methods against a synthetic recording's ground truth");
  AddInputOptions(*cmd, o->in);
  cmd->add_option("--method", o->method, "all, extremity, histogram or finger")->capture_default_str();
  cmd->add_option("--match-m", o->match_m, "A segmented hand matches a true one when their palm centres are this close, m")
      ->capture_default_str();
  cmd->add_option("--every", o->every, "Evaluate one frame in N")->capture_default_str();
  cmd->add_flag("--json", o->json, "Print one JSON object instead of the table");
  cmd->add_flag("--no-color", o->no_color, "Depth only: the finger method does not refine its rays in the colour frame");
  cmd->add_option("--verbose", o->verbose_deg,
                  "List on stderr every ray whose angular error exceeds this many degrees (frame, hand, tip pixels)")
      ->check(CLI::Range(0.0, 180.0));
  cmd->footer(
      "Each frame is segmented with the default segmenter (rgbdhand segment); every true pointing ray\n"
      "(index fingertip and the direction of its last phalanx, from groundtruth.jsonl) on a segmented\n"
      "hand is compared with each method's ray. Make a recording with, for example:\n"
      "  rgbdhand synth --out point/ --frames 300 --gestures point --seed 11\n"
      "Methods: docs/pointing.md.");
  cmd->callback([o, &g] { RunEvalPointing(*o, g); });
}

}  // namespace rgbdhand::cli
