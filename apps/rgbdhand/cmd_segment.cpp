// rgbdhand segment / eval segment: hands from depth (and colour), and their metrics against the
// ground truth of synthetic recordings (issue 5).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "cli.h"
#include "progress.h"
#include "rgbdhand/gesture_manifest.h"
#include "rgbdhand/ground_truth_io.h"
#include "rgbdhand/hand_json.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/segmentation.h"
#include "rgbdhand/skin.h"

namespace rgbdhand::cli {
namespace {

/// A default for --help: shortest decimal form.
std::string Number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

namespace fs = std::filesystem;

std::string MethodList() {
  std::string s;
  for (const auto& n : SegmentMethodNames()) s += (s.empty() ? "" : ", ") + n;
  return s;
}

SegmentMethod ParseMethod(const std::string& name) {
  const auto m = SegmentMethodFromString(name);
  if (!m) throw UsageError("unknown --method '" + name + "'; known: " + MethodList());
  return *m;
}

// ---- Inputs: recordings, gesture manifests, folders of depth images ------------------------------

bool HasExtension(const std::string& path, const std::string& ext) {
  std::string e = fs::path(path).extension().string();
  for (auto& ch : e) ch = char(std::tolower(static_cast<unsigned char>(ch)));
  return e == ext;
}

class FrameSource {
 public:
  static FrameSource Open(const InputOptions& in) {
    FrameSource src;
    std::error_code ec;
    if (HasExtension(in.input, ".csv")) {
      src.samples_ = ReadGestureManifest(in.input);
      return src;
    }
    const fs::path p(in.input);
    if (fs::is_directory(p, ec) && !fs::exists(p / "depth.txt", ec) && !fs::is_directory(p / "depth", ec)) {
      // A folder of depth images only (e.g. the SR305 sequences), unless it holds NAME_depth pairs.
      std::vector<fs::path> files;
      bool pairs = false;
      for (const auto& e : fs::directory_iterator(p, ec)) {
        if (!e.is_regular_file() || !IsImagePath(e.path().string())) continue;
        if (e.path().stem().string().find("_depth") != std::string::npos) pairs = true;
        files.push_back(e.path());
      }
      if (!pairs && !files.empty()) {
        std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
          const std::string sa = a.stem().string(), sb = b.stem().string();
          const bool na = !sa.empty() && std::all_of(sa.begin(), sa.end(), ::isdigit);
          const bool nb = !sb.empty() && std::all_of(sb.begin(), sb.end(), ::isdigit);
          if (na && nb && sa.size() != sb.size()) return sa.size() < sb.size();
          return sa < sb;
        });
        src.files_ = files;
        src.options_ = in.ToRecordingOptions();
        return src;
      }
    }
    src.reader_ = std::make_shared<RecordingReader>(OpenInput(in));
    return src;
  }

  int size() const {
    if (reader_) return reader_->size();
    if (!samples_.empty()) return int(samples_.size());
    return int(files_.size());
  }
  RgbdFrame Read(int i) const {
    if (reader_) return reader_->Read(i);
    if (!samples_.empty()) {
      RgbdFrame f = ReadGestureFrame(samples_[size_t(i)]);
      f.index = i;
      return f;
    }
    RgbdFrame f = RecordingReader::Open(files_[size_t(i)], options_).Read(0);
    f.index = i;
    return f;
  }
  std::string Name(int i) const {
    if (!samples_.empty()) return samples_[size_t(i)].id;
    if (!files_.empty()) return files_[size_t(i)].stem().string();
    char b[16];
    std::snprintf(b, sizeof b, "%06d", i);
    return b;
  }
  const RecordingReader* reader() const { return reader_.get(); }

 private:
  std::shared_ptr<RecordingReader> reader_;
  std::vector<GestureSample> samples_;
  std::vector<fs::path> files_;
  RecordingOptions options_;
};

// ---- Drawing --------------------------------------------------------------------------------------

/// Depth as grey (near = bright), over the 1st..99th percentile of the valid depths.
cv::Mat DepthGrey(const cv::Mat& depth) {
  std::vector<uint16_t> v;
  v.reserve(depth.total() / 16 + 1);
  for (int r = 0; r < depth.rows; r += 2)
    for (int c = 0; c < depth.cols; c += 2)
      if (const uint16_t d = depth.at<uint16_t>(r, c)) v.push_back(d);
  cv::Mat grey(depth.size(), CV_8UC1, cv::Scalar(0));
  if (!v.empty()) {
    std::sort(v.begin(), v.end());
    const double lo = v[v.size() / 100], hi = std::max(double(v[v.size() * 99 / 100]), lo + 1);
    depth.convertTo(grey, CV_8U, -215.0 / (hi - lo), 235.0 + 215.0 * lo / (hi - lo));
    grey.setTo(0, depth == 0);
  }
  cv::Mat bgr;
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

const cv::Scalar kHandColours[] = {{0, 200, 255}, {255, 120, 0}, {0, 255, 0}, {255, 0, 255}, {0, 128, 255}};

cv::Mat Overlay(const RgbdFrame& f, const SegmentationResult& r, const cv::Mat& gt_mask = {}) {
  cv::Mat out = DepthGrey(f.depth);
  if (!gt_mask.empty()) {
    // Ground-truth hands outlined in white.
    std::vector<std::vector<cv::Point>> cs;
    cv::findContours(gt_mask > 0, cs, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(out, cs, -1, cv::Scalar::all(255), 1);
  }
  for (const Person& p : r.people) cv::rectangle(out, p.bbox_px, cv::Scalar(90, 90, 90), 1);
  for (const HandObservation& h : r.hands) {
    const cv::Scalar col = kHandColours[size_t(h.id - 1) % 5];
    cv::Mat roi = out(h.bbox_px);
    cv::Mat tint(roi.size(), roi.type(), col);
    cv::Mat blended;
    cv::addWeighted(roi, 0.55, tint, 0.45, 0, blended);
    blended.copyTo(roi, h.Silhouette());
    if (!h.contour.empty()) cv::polylines(out, std::vector<std::vector<cv::Point>>{h.contour}, true, col, 1, cv::LINE_AA);
    if (h.wrist_found) cv::line(out, h.wrist_a_px, h.wrist_b_px, cv::Scalar(255, 255, 0), 2, cv::LINE_AA);
    cv::circle(out, h.palm_center_px, std::max(1, int(std::lround(h.palm_radius_px))), cv::Scalar(0, 0, 255), 1,
               cv::LINE_AA);
    cv::circle(out, h.palm_center_px, 2, cv::Scalar(0, 0, 255), cv::FILLED);
    cv::putText(out, std::to_string(h.id), h.bbox_px.tl() + cv::Point(0, -2), cv::FONT_HERSHEY_SIMPLEX, 0.4, col, 1,
                cv::LINE_AA);
  }
  return out;
}

/// The part of an overlay around the frame's hands (their boxes with a margin of half their size,
/// at least 64 px, square-ish), so that a contact-sheet tile shows the masks and not the room; the
/// whole overlay when there is no hand.
cv::Mat HandCloseUp(const cv::Mat& overlay, const std::vector<HandObservation>& hands) {
  if (hands.empty()) return overlay;
  cv::Rect box = hands.front().bbox_px;
  for (const HandObservation& h : hands) box |= h.bbox_px;
  const int side = std::max({64, box.width * 2, box.height * 2});
  const cv::Point centre(box.x + box.width / 2, box.y + box.height / 2);
  const cv::Rect view = cv::Rect(centre.x - side / 2, centre.y - side / 2, side, side) &
                        cv::Rect(0, 0, overlay.cols, overlay.rows);
  return view.area() > 0 ? overlay(view) : overlay;
}

cv::Mat ContactSheet(const std::vector<std::pair<std::string, cv::Mat>>& tiles, int tile_w) {
  if (tiles.empty()) return {};
  const int cols = std::min<int>(8, int(tiles.size()));
  const int rows = (int(tiles.size()) + cols - 1) / cols;
  const cv::Mat& first = tiles[0].second;
  const int tile_h = int(std::lround(double(first.rows) * tile_w / first.cols)) + 14;
  cv::Mat sheet(rows * tile_h, cols * tile_w, CV_8UC3, cv::Scalar::all(30));
  for (size_t i = 0; i < tiles.size(); ++i) {
    const int r = int(i) / cols, c = int(i) % cols;
    cv::Mat t;
    const cv::Mat& src = tiles[i].second;
    const double scale = std::min(double(tile_w) / src.cols, double(tile_h - 14) / src.rows);
    cv::resize(src, t, {std::max(1, int(src.cols * scale)), std::max(1, int(src.rows * scale))}, 0, 0,
               scale < 1 ? cv::INTER_AREA : cv::INTER_NEAREST);
    t.copyTo(sheet(cv::Rect(c * tile_w, r * tile_h + 14, t.cols, t.rows)));
    cv::putText(sheet, tiles[i].first, {c * tile_w + 2, r * tile_h + 11}, cv::FONT_HERSHEY_SIMPLEX, 0.35,
                cv::Scalar::all(230), 1, cv::LINE_AA);
  }
  return sheet;
}

// ---- Options shared by segment and eval segment ----------------------------------------------------

struct SegOptions {
  std::string method;
  std::string fuse;
  std::string skin_method = "hsv";
  double sphere_radius_m = 0;
  bool no_hold_palm = false;
  int max_hands = 2;
  bool no_people = false;
  bool no_planes = false;
  double wrist_cut_radii = 0;
  double wrist_narrowing = SegmentationParams{}.shape.wrist_narrowing_fraction;
  double wrist_crease_mm = 1000 * SegmentationParams{}.shape.wrist_crease_m;
  double wrist_step_mm = 1000 * SegmentationParams{}.shape.wrist_step_m;
  double palm_surface_ring = SegmentationParams{}.shape.palm_surface_ring_from;
  std::string palm_center;
  int edge_holes = SegmentationParams{}.edge_holes_connectivity;
  int palm_holes = SegmentationParams{}.palm_holes_connectivity;
  bool tight_edges = false;
  bool no_color_rim = false;
};

void AddSegOptions(CLI::App& cmd, SegOptions& o, bool eval) {
  cmd.add_option("--method", o.method,
                 std::string("Segmentation method: ") + MethodList() + (eval ? ", or 'all' (default all)" : " (default sphere)"));
  cmd.add_option("--fuse", o.fuse,
                 "'skin': candidates are the nearest skin points and regions are intersected with the skin mask of "
                 "the colour image (frames without colour are segmented from depth alone)")
      ->check(CLI::IsMember({"", "skin"}));
  cmd.add_option("--skin-method", o.skin_method, "Skin method for --fuse skin (a fixed-rule one: hsv, ycbcr, fix, fixhue)")
      ->capture_default_str();
  cmd.add_option("--sphere-radius-m", o.sphere_radius_m, "sphere, sphere-grow: radius, metres (default " + Number(SphereParams{}.radius_m) + ")")
      ->check(CLI::Range(0.0, 1.0));
  cmd.add_flag("--no-hold-palm", o.no_hold_palm,
               "sphere, sphere-grow: keep the first sphere even where it ends in the palm (by default, when the palm "
               "disc out to the fixed wrist cut reaches beyond the sphere, the sphere moves towards the palm "
               "centre by the shortfall and the hand is cut out again; docs/segmentation.md)");
  cmd.add_option("--max-hands", o.max_hands, "Hands per person at most, 1 or 2")->capture_default_str()->check(CLI::Range(1, 2));
  cmd.add_option("--wrist-cut-radii", o.wrist_cut_radii, "Wrist cut this many palm radii from the palm centre (default " + Number(HandShapeParams{}.wrist_cut_palm_radii) + ")")
      ->check(CLI::Range(0.5, 4.0));
  cmd.add_option("--wrist-narrowing", o.wrist_narrowing,
                 "The wrist cut moves out (up to " + Number(SegmentationParams{}.shape.wrist_cut_max_palm_radii) +
                     " palm radii) to where the mask narrows below this fraction of the palm's width, and the palm "
                     "centre is placed from that wrist line; 0 = the fixed cut and the old centre (docs/segmentation.md)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.99));
  cmd.add_option("--wrist-crease-mm", o.wrist_crease_mm,
                 "Metric depth: the wrist cut then moves to the wrist crease, the slab across the hand axis whose "
                 "median depth lies this many millimetres or more behind the two slabs on either side, searched "
                 "from half a palm radius before the cut to one beyond it; 0 = off (docs/segmentation.md)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 50.0));
  cmd.add_option("--wrist-step-mm", o.wrist_step_mm,
                 "Metric depth: a hand whose mask ends too soon after the wrist cut line for a cut, its forearm side "
                 "inferred from the shape, is still cut where the depth along its axis steps back by this many "
                 "millimetres or more (a raised hand's forearm runs behind it); 0 = off (docs/segmentation.md)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 200.0));
  cmd.add_option("--palm-surface-ring", o.palm_surface_ring,
                 "The palm surface behind the metric palm centre is the median depth of the palm disc's outer part, "
                 "from this fraction of the palm radius out, when that lies behind its middle (a fist's curled "
                 "fingers stand in front of the palm); 0 = the depth at the middle (docs/segmentation.md)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.99));
  cmd.add_option("--palm-center", o.palm_center, "Palm centre used: dt (distance-transform maximum) or erosion")
      ->check(CLI::IsMember({"", "dt", "erosion"}));
  cmd.add_option("--edge-holes", o.edge_holes,
                 "Depth holes next to a region join it through its 8 or its 4 neighbours: 4 keeps the background's "
                 "rim out (tighter masks) but breaks far, thin fingers apart (docs/segmentation.md)")
      ->capture_default_str()
      ->check(CLI::IsMember({4, 8}));
  cmd.add_option("--palm-holes", o.palm_holes,
                 "The reported palm centre of a small palm (radius under " +
                     Number(SegmentationParams{}.palm_holes_max_radius_px) +
                     " px) is measured again with the depth holes next to the region joined through its 4 or its 8 "
                     "neighbours; the same as --edge-holes = the mask's own centre. 4 keeps the background's rim "
                     "out of the palm; the mask, contour and fingers stay --edge-holes' (docs/segmentation.md)")
      ->capture_default_str()
      ->check(CLI::IsMember({4, 8}));
  cmd.add_flag("--tight-edges", o.tight_edges,
               "Tight silhouettes: an edge hole or a mixed (flying) reading behind the region joins it only where "
               "two of its 8 neighbours are region pixels (mean IoU +0.06..0.09 on the synthetic sets; far, thin "
               "fingers break apart, so pointing from 2-3 m suffers; replaces --edge-holes)");
  cmd.add_flag("--no-color-rim", o.no_color_rim,
               "Leave the silhouette's rim to the depth rule alone (by default, where the depth of a pixel at the "
               "hand's outline was lost or mixed, the colour camera decides: hand or background, whichever the "
               "pixel's colour is nearer; frames with colour and metric depth; docs/segmentation.md)");
  cmd.add_flag("--no-people", o.no_people, "Do not split the frame into people: all valid depth is one person");
  cmd.add_flag("--no-planes", o.no_planes, "Do not remove floor/ceiling planes before growing people");
}

SegmentationParams MakeParams(const SegOptions& o, SegmentMethod method) {
  SegmentationParams p;
  p.method = method;
  if (o.sphere_radius_m > 0) p.sphere.radius_m = o.sphere_radius_m;
  p.sphere.hold_palm = !o.no_hold_palm;
  p.candidates.max_hands_per_person = o.max_hands;
  p.find_people = !o.no_people;
  p.planes.enabled = !o.no_planes;
  p.edge_holes_connectivity = o.edge_holes;
  p.palm_holes_connectivity = o.palm_holes;
  p.tight_edges = o.tight_edges;
  p.color_rim.enabled = !o.no_color_rim;
  if (o.wrist_cut_radii > 0) p.shape.wrist_cut_palm_radii = o.wrist_cut_radii;
  p.shape.wrist_narrowing_fraction = o.wrist_narrowing;
  p.shape.wrist_crease_m = o.wrist_crease_mm / 1000;
  p.shape.wrist_step_m = o.wrist_step_mm / 1000;
  p.shape.palm_surface_ring_from = o.palm_surface_ring;
  if (o.wrist_narrowing == 0) p.shape.palm_center_from_wrist_palm_radii = 0;
  if (!o.palm_center.empty()) p.shape.palm_center = *PalmCenterMethodFromString(o.palm_center);
  return p;
}

std::unique_ptr<SkinDetector> MakeSkin(const SegOptions& o) {
  if (o.fuse != "skin") return nullptr;
  SkinParams sp;
  sp.method = SkinMethodFromString(o.skin_method);
  if (IsDynamic(sp.method) || NeedsModel(sp.method))
    throw UsageError("--skin-method must be a fixed-rule method (hsv, ycbcr, fix, fixhue), got " + o.skin_method);
  return std::make_unique<SkinDetector>(sp);
}

cv::Mat SkinFor(const SkinDetector* skin, const RgbdFrame& f) {
  if (!skin || !f.has_color()) return {};
  return skin->Detect(f.color).mask;
}

// ---- rgbdhand segment ------------------------------------------------------------------------------

struct SegmentCmd {
  InputOptions in;
  SegOptions seg;
  std::string out;
  int limit = 0;
  int sheet_tiles = 48;
  bool sheet_full_frames = false;
  bool contour = false;
  bool no_overlays = false;
};

void RunSegment(const SegmentCmd& o, const GlobalOptions& g) {
  const FrameSource src = FrameSource::Open(o.in);
  const SegmentMethod method = o.seg.method.empty() ? SegmentationParams{}.method : ParseMethod(o.seg.method);
  const HandSegmenter segmenter(MakeParams(o.seg, method));
  const std::unique_ptr<SkinDetector> skin = MakeSkin(o.seg);
  const fs::path out(o.out);
  fs::create_directories(out / "hand_masks");
  if (!o.no_overlays) fs::create_directories(out / "overlays");
  const int n = o.limit > 0 ? std::min(o.limit, src.size()) : src.size();
  // Frames shown in the contact sheet: evenly spread.
  std::vector<char> in_sheet(size_t(n), 0);
  const int tiles = std::min(n, o.sheet_tiles);
  for (int t = 0; t < tiles; ++t) in_sheet[size_t(int64_t(t) * n / std::max(1, tiles))] = 1;
  std::vector<std::pair<std::string, cv::Mat>> sheet;
  std::string jsonl;
  int with_hand = 0, hands_total = 0, no_color = 0;
  double ms_total = 0;
  std::vector<std::string> missed;
  Progress progress("segment", n, !g.quiet);
  for (int i = 0; i < n; ++i) {
    const RgbdFrame f = src.Read(i);
    const cv::Mat skin_mask = SkinFor(skin.get(), f);
    if (skin && !f.has_color()) ++no_color;
    const auto t0 = std::chrono::steady_clock::now();
    const SegmentationResult r = segmenter.Segment(f, skin_mask);
    ms_total += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    char name[16];
    std::snprintf(name, sizeof name, "%06d.png", i);
    WriteImage(out / "hand_masks" / name, PaintHandSilhouettes(r.hands, f.depth.size()));
    if (!r.hands.empty()) ++with_hand;
    else missed.push_back(src.Name(i));
    hands_total += int(r.hands.size());
    jsonl += FrameHandsToJson(i, f.timestamp_us, r.hands, {.contour = o.contour});
    jsonl.pop_back();  // the closing brace: add the frame's name
    nlohmann::json people = nlohmann::json::array();
    for (const Person& p : r.people)
      people.push_back({{"id", p.id}, {"bbox_px", {p.bbox_px.x, p.bbox_px.y, p.bbox_px.width, p.bbox_px.height}},
                        {"area_px", p.area_px}, {"depth_units", p.depth_units}, {"full_size", p.full_size}});
    jsonl += ",\"name\":" + nlohmann::json(src.Name(i)).dump() + ",\"people\":" + people.dump() + "}\n";
    if (!o.no_overlays || in_sheet[size_t(i)]) {
      cv::Mat gt_mask;
      if (src.reader() && src.reader()->info().has_ground_truth) {
        const FrameGroundTruth gt = GroundTruthFromJson(src.reader()->GroundTruth(i).value_or("{}"));
        if (!gt.hand_mask.empty()) cv::extractChannel(ReadColorImage(fs::path(o.in.input) / gt.hand_mask), gt_mask, 0);
      }
      const cv::Mat ov = Overlay(f, r, gt_mask);
      if (!o.no_overlays) WriteImage(out / "overlays" / name, ov);
      if (in_sheet[size_t(i)]) {
        sheet.emplace_back(src.Name(i) + " (" + std::to_string(r.hands.size()) + ")",
                           o.sheet_full_frames ? ov : HandCloseUp(ov, r.hands));
      }
    }
    progress.Update(i + 1);
  }
  progress.Finish();
  WriteFileAtomically(out / "hands.jsonl", [&](const fs::path& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    f << jsonl;
    if (!f) throw IoError("cannot write " + tmp.string());
  });
  if (!sheet.empty()) WriteImage(out / "contact_sheet.png", ContactSheet(sheet, 200));
  std::printf("segment (%s%s): %d frames, a hand in %d (%.1f %%), %d hands, %.2f ms per frame -> %s\n",
              ToString(method).c_str(), skin ? ", fused with skin" : "", n, with_hand,
              n > 0 ? 100.0 * with_hand / n : 0.0, hands_total, n > 0 ? ms_total / n : 0.0, o.out.c_str());
  if (!missed.empty()) {
    std::string list;
    for (size_t i = 0; i < missed.size() && i < 20; ++i) list += (i ? ", " : "") + missed[i];
    Note(g, "no hand in: " + list + (missed.size() > 20 ? ", ..." : ""));
  }
  if (no_color > 0) Note(g, std::to_string(no_color) + " frames had no colour and were segmented from depth alone");
}

// ---- rgbdhand eval segment ---------------------------------------------------------------------------

struct EvalCmd {
  InputOptions in;
  SegOptions seg;
  bool json = false;
  int limit = 0;
  int min_gt_px = 20;
  bool verbose = false;
};

struct Stats {
  std::string method;
  int64_t gt = 0, pred = 0, tp = 0;
  double iou_sum = 0;
  std::vector<double> palm_err_mm;
  double ms = 0;
  int frames = 0;
  double Precision() const { return pred > 0 ? double(tp) / pred : (gt == 0 ? 1.0 : 0.0); }
  double Recall() const { return gt > 0 ? double(tp) / gt : 1.0; }
  double MeanIou() const { return tp > 0 ? iou_sum / tp : 0.0; }
  double Median() const {
    if (palm_err_mm.empty()) return NAN;
    std::vector<double> v = palm_err_mm;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  }
  double Mean() const {
    if (palm_err_mm.empty()) return NAN;
    double s = 0;
    for (double e : palm_err_mm) s += e;
    return s / palm_err_mm.size();
  }
};

void Score(const FrameGroundTruth& gt, const cv::Mat& gt_mask, const SegmentationResult& r, int min_gt_px, Stats& st,
           bool verbose) {
  std::vector<const HandGroundTruth*> hands;
  std::vector<int> gt_area;
  for (const HandGroundTruth& h : gt.hands) {
    const int a = cv::countNonZero(gt_mask == h.id);
    if (a < min_gt_px) continue;
    hands.push_back(&h);
    gt_area.push_back(a);
  }
  st.gt += int64_t(hands.size());
  st.pred += int64_t(r.hands.size());
  // IoU of every pair; greedy matching by the largest IoU.
  struct Pair {
    double iou;
    size_t g, p;
  };
  std::vector<Pair> pairs;
  std::vector<int> pred_area;
  for (const HandObservation& p : r.hands) pred_area.push_back(cv::countNonZero(p.Silhouette()));
  for (size_t gi = 0; gi < hands.size(); ++gi) {
    for (size_t pi = 0; pi < r.hands.size(); ++pi) {
      const HandObservation& p = r.hands[pi];
      const cv::Mat& pixels = p.Silhouette();  // the best estimate of the hand's pixels
      const int inter = cv::countNonZero((gt_mask(p.bbox_px) == hands[gi]->id) & pixels);
      if (inter == 0) continue;
      const double iou = double(inter) / double(gt_area[gi] + pred_area[pi] - inter);
      pairs.push_back({iou, gi, pi});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.iou > b.iou; });
  std::vector<char> gused(hands.size(), 0), pused(r.hands.size(), 0);
  for (const Pair& pr : pairs) {
    if (pr.iou < 0.5) break;
    if (gused[pr.g] || pused[pr.p]) continue;
    gused[pr.g] = pused[pr.p] = 1;
    ++st.tp;
    st.iou_sum += pr.iou;
    const HandObservation& p = r.hands[pr.p];
    if (p.metric && std::isfinite(p.palm_center_m.x)) {
      const cv::Vec3d& t = hands[pr.g]->palm_center_m;
      st.palm_err_mm.push_back(1000.0 * cv::norm(cv::Vec3d(p.palm_center_m.x, p.palm_center_m.y, p.palm_center_m.z) - t));
    }
  }
  if (!verbose) return;
  for (size_t gi = 0; gi < hands.size(); ++gi) {
    if (gused[gi]) continue;
    double best = 0;
    for (const Pair& pr : pairs)
      if (pr.g == gi) best = std::max(best, pr.iou);
    std::fprintf(stderr, "%s frame %d: missed hand %d (%d px, palm at %.0f,%.0f), best IoU %.2f\n", st.method.c_str(),
                 gt.frame, hands[gi]->id, gt_area[gi], hands[gi]->palm_center_px.col, hands[gi]->palm_center_px.row, best);
  }
  for (size_t pi = 0; pi < r.hands.size(); ++pi) {
    if (pused[pi]) continue;
    const HandObservation& p = r.hands[pi];
    std::fprintf(stderr, "%s frame %d: false hand at %.0f,%.0f (%d px, person %d)\n", st.method.c_str(), gt.frame,
                 p.palm_center_px.x, p.palm_center_px.y, p.area_px, p.person_id);
  }
}

void RunEval(const EvalCmd& o, const GlobalOptions& g) {
  const FrameSource src = FrameSource::Open(o.in);
  const RecordingReader* reader = src.reader();
  if (!reader || !reader->info().has_ground_truth)
    throw UsageError("eval segment needs a recording with groundtruth.jsonl and hand masks (rgbdhand synth writes one): " +
                     o.in.input);
  std::vector<SegmentMethod> methods;
  if (o.seg.method.empty() || o.seg.method == "all") {
    for (const auto& n : SegmentMethodNames()) methods.push_back(*SegmentMethodFromString(n));
  } else {
    std::stringstream ss(o.seg.method);
    std::string item;
    while (std::getline(ss, item, ',')) methods.push_back(ParseMethod(item));
  }
  std::vector<HandSegmenter> segs;
  std::vector<Stats> stats;
  for (SegmentMethod m : methods) {
    segs.emplace_back(MakeParams(o.seg, m));
    stats.push_back({});
    stats.back().method = ToString(m);
  }
  const std::unique_ptr<SkinDetector> skin = MakeSkin(o.seg);
  const int n = o.limit > 0 ? std::min(o.limit, src.size()) : src.size();
  Progress progress("eval segment", n, !g.quiet);
  for (int i = 0; i < n; ++i) {
    const RgbdFrame f = src.Read(i);
    const FrameGroundTruth gt = GroundTruthFromJson(reader->GroundTruth(i).value_or("{}"));
    if (gt.hand_mask.empty()) throw IoError("frame " + std::to_string(i) + " of " + o.in.input + " has no hand_mask in its ground truth");
    cv::Mat gt_mask;
    cv::extractChannel(ReadColorImage(fs::path(o.in.input) / gt.hand_mask), gt_mask, 0);
    const cv::Mat skin_mask = SkinFor(skin.get(), f);
    for (size_t k = 0; k < segs.size(); ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      const SegmentationResult r = segs[k].Segment(f, skin_mask);
      stats[k].ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      ++stats[k].frames;
      Score(gt, gt_mask, r, o.min_gt_px, stats[k], o.verbose);
    }
    progress.Update(i + 1);
  }
  progress.Finish();
  if (o.json) {
    nlohmann::ordered_json j;
    j["input"] = o.in.input;
    j["frames"] = n;
    j["fuse"] = o.seg.fuse;
    j["rows"] = nlohmann::json::array();
    for (const Stats& s : stats) {
      nlohmann::ordered_json x;
      x["method"] = s.method;
      x["gt_hands"] = s.gt;
      x["pred_hands"] = s.pred;
      x["tp"] = s.tp;
      x["precision"] = s.Precision();
      x["recall"] = s.Recall();
      x["mean_iou"] = s.MeanIou();
      x["median_palm_error_mm"] = std::isfinite(s.Median()) ? nlohmann::json(s.Median()) : nlohmann::json(nullptr);
      x["mean_palm_error_mm"] = std::isfinite(s.Mean()) ? nlohmann::json(s.Mean()) : nlohmann::json(nullptr);
      x["ms_per_frame"] = s.frames ? s.ms / s.frames : 0.0;
      j["rows"].push_back(x);
    }
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("segmentation evaluation on %s (%d frames; a hand is found at mask IoU >= 0.5; GT hands of >= %d px)%s\n",
              o.in.input.c_str(), n, o.min_gt_px, skin ? ", fused with skin" : "");
  std::printf("%-12s %7s %7s %7s %9s %7s %8s %11s %9s %8s\n", "method", "gt", "pred", "found", "precision", "recall",
              "meanIoU", "palm_med_mm", "palm_mean", "ms/frame");
  for (const Stats& s : stats) {
    std::printf("%-12s %7lld %7lld %7lld %9.4f %7.4f %8.4f %11.1f %9.1f %8.2f\n", s.method.c_str(), (long long)s.gt,
                (long long)s.pred, (long long)s.tp, s.Precision(), s.Recall(), s.MeanIou(), s.Median(), s.Mean(),
                s.frames ? s.ms / s.frames : 0.0);
  }
}

}  // namespace

void AddSegmentCommands(CLI::App& app, const GlobalOptions& g) {
  {
    auto o = std::make_shared<SegmentCmd>();
    CLI::App* cmd = app.add_subcommand(
        "segment",
        "Find people and hands in every frame: people as grown depth layers, hand candidates at each person's "
        "nearest point (or nearest skin point with --fuse skin), a hand region by --method, cut at the wrist, with "
        "contour and palm centre. Writes DIR/hand_masks/NNNNNN.png (pixel = hand id), DIR/overlays/NNNNNN.png, "
        "DIR/hands.jsonl and DIR/contact_sheet.png. INPUT may also be a gesture manifest (.csv) or a folder of "
        "depth images only (give the camera with --calibration). See docs/segmentation.md.");
    AddInputOptions(*cmd, o->in);
    cmd->add_option("--out", o->out, "Output folder (created; existing files are replaced)")->required();
    AddSegOptions(*cmd, o->seg, false);
    cmd->add_option("--limit", o->limit, "Segment at most this many frames; 0 = all")->capture_default_str();
    cmd->add_option("--sheet-tiles", o->sheet_tiles, "Frames in the contact sheet (evenly spread)")
        ->capture_default_str()
        ->check(CLI::Range(1, 400));
    cmd->add_flag("--contour", o->contour, "Write each hand's contour into hands.jsonl");
    cmd->add_flag("--sheet-full-frames", o->sheet_full_frames,
                  "Contact sheet tiles show whole frames (default: close-ups around the frame's hands)");
    cmd->add_flag("--no-overlays", o->no_overlays, "Do not write DIR/overlays/ (the contact sheet is still written)");
    cmd->callback([o, &g] { RunSegment(*o, g); });
  }
  {
    auto o = std::make_shared<EvalCmd>();
    CLI::App* cmd = EvalCommand(app)->add_subcommand(
        "segment",
        "Compare hand segmentation with a synthetic recording's ground truth (groundtruth.jsonl + hand_masks/): "
        "per method, hand detection precision and recall (a ground-truth hand counts as found when a hand's mask "
        "has IoU >= 0.5 with it), the mean IoU of the found hands, and the palm-centre error in millimetres.");
    AddInputOptions(*cmd, o->in);
    AddSegOptions(*cmd, o->seg, true);
    cmd->add_flag("--json", o->json, "Print JSON instead of the table");
    cmd->add_flag("--verbose", o->verbose, "List every missed and every false hand on stderr");
    cmd->add_option("--limit", o->limit, "Use at most this many frames; 0 = all")->capture_default_str();
    cmd->add_option("--min-gt-px", o->min_gt_px,
                    "Ground-truth hands with fewer visible pixels are not counted (hands leaving the image)")
        ->capture_default_str();
    cmd->callback([o, &g] { RunEval(*o, g); });
  }
}

}  // namespace rgbdhand::cli
