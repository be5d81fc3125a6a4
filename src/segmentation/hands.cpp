// Hand candidates and the five region methods, confined to a region of interest around each
// candidate, then DescribeHand (hand_shape.h): de-noising, palm centre, wrist cut.

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>

#include <opencv2/imgproc.hpp>

#include "internal/check.h"
#include "internal/hand_shape_internal.h"
#include "internal/kernels.h"
#include "rgbdhand/error.h"
#include "seg_internal.h"

namespace rgbdhand {
namespace {

using internal::DepthScale;

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

cv::Rect SquareRoi(cv::Point c, double half_px, cv::Size size) {
  const int h = std::max(2, int(std::ceil(half_px)));
  return cv::Rect(c.x - h, c.y - h, 2 * h + 1, 2 * h + 1) & cv::Rect(0, 0, size.width, size.height);
}

// 3D distance^2 (metric) between pixel (col, row) at depth d (units) and a point; the caller
// passes precomputed normalised coordinates.
struct Geometry {
  const DepthScale& s;
  double Xn(int col) const { return (col - s.k.cx) / s.k.fx; }
  double Yn(int row) const { return (row - s.k.cy) / s.k.fy; }
  cv::Point3d At(int col, int row, double d_units) const {
    const double z = d_units * s.unit_m;
    return {Xn(col) * z, Yn(row) * z, z};
  }
};

// AwayFromArm: at least this many region exits away from the arm move the candidate.
constexpr int kMinExitsAwayFromArm = 3;

struct Region {
  cv::Rect roi;
  cv::Mat mask;  // CV_8UC1 of roi's size, 255 = in
  std::optional<cv::Point2d> arm_hint;
  int exit_sectors = 0;  // of 16 directions around the candidate, those where the region leaves the ROI
  // Exits more than 120 degrees from the arm hint's direction (around the candidate): the hand goes
  // on beyond the region on the side away from the arm, so the candidate was on the wrist or forearm.
  int exits_away_from_arm = 0;
};

// Components of a person's front part: `labels` (CV_32S) cover `roi`, a box in the person's bbox
// coordinates holding every front pixel; outside it there is no component (label 0).
struct FrontParts {
  cv::Mat labels;
  cv::Rect roi;
  int At(cv::Point p) const { return roi.contains(p) ? labels.at<int>(p - roi.tl()) : 0; }
  // Label of bbox column c in bbox row r (r, c inside roi).
  const int* Row(int r) const { return labels.ptr<int>(r - roi.y); }
};

// Person-wise candidate search data: the median-filtered depth of the person's box.
struct PersonView {
  const Person* person = nullptr;
  cv::Mat robust;  // CV_16UC1 of bbox size, robust depth (0 = invalid or not this person)
  // The front part's components (see FrontComponents), kept for the threshold they were made
  // with: the arm-end search and the second hand's exclusion use the same one by default.
  mutable bool front_made = false;
  mutable double front_threshold = -1;
  mutable FrontParts front;
  // The body's centre (see BodyCentre), made once for both hands' arm-end searches; nullopt when
  // the person has no pixel near its median depth.
  mutable bool body_made = false;
  mutable std::optional<cv::Point3d> body;
};

class Segmentation {
 public:
  Segmentation(const SegmentationParams& p, const RgbdFrame& f, const cv::Mat& skin_color)
      : p_(p), frame_(f), depth_(f.depth), skin_color_(skin_color), crop_shape_(p.shape) {
    crop_shape_.wrist_crease_m = 0;
    crop_shape_.wrist_step_m = 0;
    s_.metric = f.depth_unit_m > 0;
    s_.unit_m = f.depth_unit_m;
    s_.k = f.calibration.depth;
    s_.rows = f.depth.rows;
  }

  SegmentationResult Run() {
    SegmentationResult out;
    const auto t0 = std::chrono::steady_clock::now();
    internal::PeopleResult people = internal::FindPeople(depth_, s_, p_);
    labels_ = people.labels;
    out.timings.people_ms = MsSince(t0);
    const auto t1 = std::chrono::steady_clock::now();
    for (const Person& person : people.people) HandsOfPerson(person, out);
    for (size_t i = 0; i < out.hands.size(); ++i) out.hands[i].id = int(i + 1);
    out.people = std::move(people.people);
    out.person_labels = labels_;
    out.timings.hands_ms = MsSince(t1);
    return out;
  }

 private:
  PersonView MakeView(const Person& person) const {
    PersonView v;
    v.person = &person;
    const cv::Mat d = depth_(person.bbox_px);
    if (p_.candidates.robust_window_px > 1) {
      // Filtered as float: OpenCV's 5x5 median of 16-bit images takes 2.5 times as long as that of
      // float ones (measured, 400x200: 0.98 against 0.39 ms), and 16-bit values are exact in float,
      // so the result is the same.
      // Only the person's own pixels keep a value, so the median is taken band by band (kBand rows)
      // over the columns the person's mask spans in the band: each band's rectangle grown by the
      // window's half width (inside the box), so every window the band needs lies within it and the
      // values are those of one median over the whole box.
      cv::Mat f;
      d.convertTo(f, CV_32F);
      v.robust = cv::Mat(d.size(), CV_16UC1, cv::Scalar(0));
      const int half = p_.candidates.robust_window_px / 2;
      constexpr int kBand = 64;
      cv::Mat band_median;
      for (int y0 = 0; y0 < d.rows; y0 += kBand) {
        const int y1 = std::min(d.rows, y0 + kBand);
        const cv::Rect span = cv::boundingRect(person.mask.rowRange(y0, y1));
        if (span.empty()) continue;
        const cv::Rect need(span.x, y0, span.width, y1 - y0);
        const cv::Rect grown = cv::Rect(need.x - half, need.y - half, need.width + 2 * half, need.height + 2 * half) &
                               cv::Rect(0, 0, d.cols, d.rows);
        cv::medianBlur(f(grown), band_median, p_.candidates.robust_window_px);
        band_median(need - grown.tl()).convertTo(v.robust(need), CV_16U);
      }
    } else {
      v.robust = d.clone();
    }
    // Only this person's pixels whose raw depth is valid too.
    v.robust.setTo(0, ~person.mask);
    v.robust.setTo(0, d == 0);
    return v;
  }

  // 8-connected components of the person's front part: pixels whose robust depth is valid and
  // below `threshold` units, closed with a 7x7 ellipse so that small gaps (edge holes, flying
  // pixels) do not split a hand from its forearm. The front part is the hands and forearms, a small
  // part of the person's box, so the closing and the labelling cover only the front pixels' box
  // grown by twice the kernel's half width: the dilation stays within the box grown once, and a
  // pixel within the half width of the grown box's edge is outside the dilation, so eroded away
  // whatever lies beyond the edge. The components are those of the whole box.
  const FrontParts& FrontComponents(const PersonView& v, double threshold) const {
    if (!v.front_made || v.front_threshold != threshold) {
      constexpr int kHalf = 3;
      // robust < threshold <=> robust <= ceil(threshold) - 1 (whole numbers).
      cv::Mat front;
      cv::inRange(v.robust, cv::Scalar(1), cv::Scalar(std::ceil(threshold) - 1), front);
      const cv::Rect b = cv::boundingRect(front);
      FrontParts& fp = v.front;
      fp.roi = b.empty() ? cv::Rect()
                         : cv::Rect(b.x - 2 * kHalf, b.y - 2 * kHalf, b.width + 4 * kHalf, b.height + 4 * kHalf) &
                               cv::Rect(0, 0, front.cols, front.rows);
      fp.labels.release();
      if (!fp.roi.empty()) {
        // A matrix of its own: the closing treats what lies beyond its edges as border.
        cv::Mat part = front(fp.roi).clone();
        cv::morphologyEx(part, part, cv::MORPH_CLOSE,
                         cv::getStructuringElement(cv::MORPH_ELLIPSE, {2 * kHalf + 1, 2 * kHalf + 1}));
        cv::connectedComponents(part, fp.labels, 8, CV_32S);
      }
      v.front_threshold = threshold;
      v.front_made = true;
    }
    return v.front;
  }

  // Nearest candidate of a person. `excluded` (bbox size, may be empty) marks pixels not to use;
  // `front_only` restricts to pixels at least the protrusion in front of the person's median.
  std::optional<HandCandidate> Nearest(const PersonView& v, const cv::Mat& excluded, const cv::Mat& skin,
                                       bool front_only, double protrusion_units = -1) const {
    const Person& person = *v.person;
    const double protrusion = protrusion_units >= 0
                                  ? protrusion_units
                                  : s_.Units(p_.candidates.min_protrusion_m, p_.candidates.min_protrusion_units);
    const double max_d = front_only ? person.depth_units - protrusion : 1e18;
    const Geometry g{s_};
    cv::Point best_px(-1, -1);
    if (skin.empty() || !s_.metric) {
      // The key is the depth itself: a branch-free minimum per row (which the compiler vectorises),
      // then the row's first pixel holding it; rows in order, so the first nearest pixel in scan
      // order wins, as in the general loop below.
      const int limit = max_d >= 65535.0 ? 65535 : int(std::floor(max_d));
      const std::vector<uint8_t> none(size_t(v.robust.cols), 0), all(size_t(v.robust.cols), 255);
      int best_d = 65536;
      for (int r = 0; r < v.robust.rows; ++r) {
        const uint16_t* d = v.robust.ptr<uint16_t>(r);
        const uint8_t* e = excluded.empty() ? none.data() : excluded.ptr<uint8_t>(r);
        const uint8_t* sk = skin.empty() ? all.data() : skin.ptr<uint8_t>(r);
        const int row_min = internal::RowMinDepth(d, e, sk, v.robust.cols, limit);
        if (row_min >= best_d) continue;
        for (int c = 0; c < v.robust.cols; ++c) {
          if (d[c] == row_min && e[c] == 0 && sk[c] != 0) {
            best_d = row_min;
            best_px = {c, r};
            break;
          }
        }
      }
    } else {
      // Skin in metric depth: nearest by Euclidean distance in camera space.
      double best = 1e300;
      for (int r = 0; r < v.robust.rows; ++r) {
        const uint16_t* d = v.robust.ptr<uint16_t>(r);
        const uint8_t* e = excluded.empty() ? nullptr : excluded.ptr<uint8_t>(r);
        const uint8_t* sk = skin.ptr<uint8_t>(r);
        const int row = r + person.bbox_px.y;
        for (int c = 0; c < v.robust.cols; ++c) {
          if (!d[c] || d[c] > max_d || (e && e[c]) || !sk[c]) continue;
          const cv::Point3d q = g.At(c + person.bbox_px.x, row, d[c]);
          const double key = q.dot(q);
          if (key < best) {
            best = key;
            best_px = {c, r};
          }
        }
      }
    }
    if (best_px.x < 0) return std::nullopt;
    HandCandidate cand;
    cand.person_id = person.id;
    cand.full_size_person = person.full_size;
    cand.px = best_px + person.bbox_px.tl();
    cand.depth_units = v.robust.at<uint16_t>(best_px);
    if (s_.metric) cand.point_m = g.At(cand.px.x, cand.px.y, cand.depth_units);
    cand.from_skin = !skin.empty();
    return cand;
  }

  cv::Mat SkinOfPerson(const Person& person) const {
    if (skin_color_.empty()) return {};
    cv::Mat skin = SkinMaskAtDepth(depth_, frame_.depth_unit_m, frame_.calibration, skin_color_, person.bbox_px);
    skin &= person.mask;
    cv::Mat eroded;
    cv::erode(skin, eroded, cv::Mat());
    if (cv::countNonZero(eroded) >= p_.candidates.min_skin_px) return eroded;
    if (cv::countNonZero(skin) >= p_.candidates.min_skin_px) return skin;
    return {};
  }

  // The method's rough region around a candidate.
  Region RegionAround(const HandCandidate& c) const {
    const SegmentationParams& p = p_;
    const cv::Size size = depth_.size();
    Region reg;
    const double d0 = c.depth_units;
    const Geometry g{s_};
    const uint8_t pid = uint8_t(c.person_id);
    auto own = [&](uint8_t label) { return label == 0 || label == pid; };
    switch (p.method) {
      case SegmentMethod::kBand:
      case SegmentMethod::kRect: {
        const bool band = p.method == SegmentMethod::kBand;
        const double half = band ? s_.Pixels(p.band.half_body_m, p.band.half_body_fraction, d0)
                                 : s_.Pixels(p.rect.half_size_m, p.rect.half_size_fraction, d0);
        const double t = band ? s_.Units(p.band.offset_m, p.band.offset_units) : s_.Units(p.rect.threshold_m, p.rect.threshold_units);
        reg.roi = SquareRoi(c.px, half, size);
        reg.mask = cv::Mat(reg.roi.size(), CV_8UC1, cv::Scalar(0));
        const double r2 = half * half;
        for (int r = 0; r < reg.roi.height; ++r) {
          const uint16_t* d = depth_.ptr<uint16_t>(r + reg.roi.y) + reg.roi.x;
          const uint8_t* l = labels_.ptr<uint8_t>(r + reg.roi.y) + reg.roi.x;
          uint8_t* m = reg.mask.ptr<uint8_t>(r);
          const double dr = r + reg.roi.y - c.px.y;
          for (int col = 0; col < reg.roi.width; ++col) {
            if (!d[col] || !own(l[col]) || std::abs(d[col] - d0) > t) continue;
            if (band) {  // within half a body length (a disc) of the hand
              const double dc = col + reg.roi.x - c.px.x;
              if (dr * dr + dc * dc > r2) continue;
            }
            m[col] = 255;
          }
        }
        break;
      }
      case SegmentMethod::kSphere:
      case SegmentMethod::kSphereGrow:
      case SegmentMethod::kGrow: {
        const bool sphere = p.method != SegmentMethod::kGrow;
        double half = 0, ru = 0, rpx = 0;
        if (sphere) {
          if (s_.metric) {
            half = p.sphere.radius_m * s_.k.fx / std::max(d0 * s_.unit_m - p.sphere.radius_m * 0.25, 0.05);
          } else {
            half = p.sphere.radius_fraction * s_.rows;
            rpx = half;
            ru = p.sphere.radius_units;
          }
        } else {
          half = s_.Pixels(p.grow.max_radius_m, p.grow.max_radius_fraction, d0);
        }
        reg.roi = SquareRoi(c.px, half, size);
        // allowed: 255 inside the sphere (or the whole ROI for grow), own label, valid depth.
        cv::Mat allowed(reg.roi.size(), CV_8UC1, cv::Scalar(0));
        const double R2 = p.sphere.radius_m * p.sphere.radius_m;
        const cv::Point3d c3 = c.point_m;
        for (int r = 0; r < reg.roi.height; ++r) {
          const int row = r + reg.roi.y;
          const uint16_t* d = depth_.ptr<uint16_t>(row) + reg.roi.x;
          const uint8_t* l = labels_.ptr<uint8_t>(row) + reg.roi.x;
          uint8_t* m = allowed.ptr<uint8_t>(r);
          const double yn = g.Yn(row);
          for (int col = 0; col < reg.roi.width; ++col) {
            if (!d[col] || !own(l[col])) continue;
            if (sphere) {
              if (s_.metric) {
                const double z = d[col] * s_.unit_m;
                const double dx = g.Xn(col + reg.roi.x) * z - c3.x, dy = yn * z - c3.y, dz = z - c3.z;
                if (dx * dx + dy * dy + dz * dz > R2) continue;
              } else {
                const double dr = (row - c.px.y) / rpx, dc = (col + reg.roi.x - c.px.x) / rpx, dd = (d[col] - d0) / ru;
                if (dr * dr + dc * dc + dd * dd > 1.0) continue;
              }
            }
            m[col] = 255;
          }
        }
        if (p.method == SegmentMethod::kSphere) {
          reg.mask = allowed;
          break;
        }
        // Seed growing inside `allowed`, from every pixel near the candidate in depth (a single
        // seed may sit on an island of edge noise).
        const double step = s_.Units(p.grow.step_m, p.grow.step_units);
        cv::Mat f;
        depth_(reg.roi).convertTo(f, CV_32F);
        cv::Mat flood(reg.roi.height + 2, reg.roi.width + 2, CV_8UC1, cv::Scalar(1));
        flood(cv::Rect(1, 1, reg.roi.width, reg.roi.height)).setTo(0, allowed);
        const cv::Point seed = c.px - reg.roi.tl();
        const int sr = p_.candidates.robust_window_px / 2 + 1;
        for (int r = std::max(0, seed.y - sr); r <= std::min(reg.roi.height - 1, seed.y + sr); ++r) {
          for (int col = std::max(0, seed.x - sr); col <= std::min(reg.roi.width - 1, seed.x + sr); ++col) {
            if (flood.at<uint8_t>(r + 1, col + 1) || std::abs(f.at<float>(r, col) - d0) > 2 * step) continue;
            cv::floodFill(f, flood, {col, r}, cv::Scalar(0), nullptr, cv::Scalar(step), cv::Scalar(step),
                          4 | cv::FLOODFILL_MASK_ONLY | (255 << 8));
          }
        }
        cv::compare(flood(cv::Rect(1, 1, reg.roi.width, reg.roi.height)), cv::Scalar(255), reg.mask, cv::CMP_EQ);
        break;
      }
    }
    // Arm hint: where the region leaves the ROI (the forearm continues beyond it): region pixels on
    // the ROI border, or for the sphere methods in the outer shell of the sphere.
    std::array<int, 16> sectors{};
    const bool shell = (p.method == SegmentMethod::kSphere || p.method == SegmentMethod::kSphereGrow) && s_.metric;
    const double shell2 = std::pow(0.85 * p.sphere.radius_m, 2);
    auto IsExit = [&](int r, int col) {
      if (r == 0 || r == reg.mask.rows - 1 || col == 0 || col == reg.mask.cols - 1) return true;
      if (!shell) return false;
      const int row = r + reg.roi.y;
      const double z = depth_.at<uint16_t>(row, col + reg.roi.x) * s_.unit_m;
      const double dx = g.Xn(col + reg.roi.x) * z - c.point_m.x, dy = g.Yn(row) * z - c.point_m.y,
                   dz = z - c.point_m.z;
      return dx * dx + dy * dy + dz * dz >= shell2;
    };
    // The forearm goes on beyond the region, fingers end: exit pixels from which the person's
    // surface continues outwards (away from the candidate) without a depth step, over a few
    // centimetres. A finger ends in the background or drops onto the body behind it by a step
    // far larger than any step along an arm.
    const double step_tol = s_.Units(0.025, 3);
    const cv::Rect full(0, 0, depth_.cols, depth_.rows);
    struct Exit {
      cv::Point px;
      int sector;
      bool continues;
    };
    std::vector<Exit> exits;
    for (int r = 0; r < reg.mask.rows; ++r) {
      const uint8_t* m = reg.mask.ptr<uint8_t>(r);
      const int row = r + reg.roi.y;
      const uint16_t* d = depth_.ptr<uint16_t>(row) + reg.roi.x;
      for (int col = 0; col < reg.mask.cols; ++col) {
        if (!m[col] || !IsExit(r, col)) continue;
        const cv::Point pi(col + reg.roi.x, row);
        const double a = std::atan2(row - c.px.y, pi.x - c.px.x);
        const int sector = std::clamp(int((a + CV_PI) / (2 * CV_PI) * 16), 0, 15);
        // The torso test counts the directions in which the region's surface leaves it; a flying
        // pixel (a lone mixed depth between a near hand and the body) is no surface. Around a hand
        // at 1 m they reach the sphere's shell in most directions, and the hand was rejected as a
        // torso (then the next candidate, on its arm, cut its fingers off).
        if (SurfaceNeighbours(reg, r, col, d[col], step_tol) >= 2) sectors[size_t(sector)] += 1;
        // Continuing both ways: outwards (the arm goes on) and inwards, towards the candidate (the
        // exit is joined to the hand; a body close behind a hand has region pixels beside the
        // fingers, from which the body goes on outwards but which a depth step parts from the hand).
        exits.push_back({pi, sector, d[col] && ContinuesAlong(pi, c.px, d[col], pid, step_tol, full, 0.05) &&
                                         ContinuesAlong(pi, c.px, d[col], pid, step_tol, full, -0.03)});
      }
    }
    // The arm hint is the centre of the continuing exits in the densest three neighbouring sectors
    // (a forearm leaves in one direction; a mean over all exits would land between it and the
    // fingers' mixed pixels). Without enough continuing exits (a pixel or two is edge noise) there
    // is no hint and DescribeHand decides from the mask's shape: the exits of a far hand whose
    // forearm hides behind it are the fingers' and the body's, and a hint from them cut the finger
    // off as the forearm (issue 7).
    const int n = static_cast<int>(exits.size());
    std::array<int, 16> counts{};
    int hn = 0;
    for (const Exit& e : exits) {
      if (!e.continues) continue;
      counts[size_t(e.sector)] += 1;
      ++hn;
    }
    int best_sector = -1, best_count = 0;
    for (int k = 0; k < 16; ++k) {
      const int w = counts[size_t((k + 15) % 16)] + counts[size_t(k)] + counts[size_t((k + 1) % 16)];
      if (w > best_count) {
        best_count = w;
        best_sector = k;
      }
    }
    if (best_sector >= 0 && hn >= std::max(3, n / 12)) {
      double hx = 0, hy = 0;
      int used = 0;
      for (const Exit& e : exits) {
        const int dk = (e.sector - best_sector + 16) % 16;
        if (e.continues && (dk <= 1 || dk == 15)) {
          hx += e.px.x;
          hy += e.px.y;
          ++used;
        }
      }
      reg.arm_hint = cv::Point2d(hx / used, hy / used);
      const cv::Point2d arm = *reg.arm_hint - cv::Point2d(c.px);
      const double arm_len = std::hypot(arm.x, arm.y);
      if (arm_len > 0) {
        for (const Exit& e : exits) {
          const cv::Point2d q = cv::Point2d(e.px) - cv::Point2d(c.px);
          const double q_len = std::hypot(q.x, q.y);
          if (q_len > 0 && q.dot(arm) < -0.5 * q_len * arm_len) ++reg.exits_away_from_arm;
        }
      }
    }
    for (int k : sectors) reg.exit_sectors += k >= 2 ? 1 : 0;
    return reg;
  }

  // Of the 8 neighbours of region pixel (r, col) (ROI coordinates, depth d), those in the region
  // whose depth is within step_tol of d.
  int SurfaceNeighbours(const Region& reg, int r, int col, uint16_t d, double step_tol) const {
    if (!d) return 0;
    int n = 0;
    for (int dy = -1; dy <= 1; ++dy) {
      const int rr = r + dy;
      if (rr < 0 || rr >= reg.mask.rows) continue;
      const uint8_t* m = reg.mask.ptr<uint8_t>(rr);
      const uint16_t* dn = depth_.ptr<uint16_t>(rr + reg.roi.y) + reg.roi.x;
      for (int dx = -1; dx <= 1; ++dx) {
        const int cc = col + dx;
        if ((dx == 0 && dy == 0) || cc < 0 || cc >= reg.mask.cols || !m[cc] || !dn[cc]) continue;
        if (std::abs(double(dn[cc]) - d) <= step_tol) ++n;
      }
    }
    return n;
  }

  // Walks from `from` directly away from `centre` for walk_m metres (negative: towards it; for
  // relative depth 12 % of the image height per 5 cm) through the person's valid pixels: true when
  // every step between consecutive valid samples stays under `step_tol` depth units and the walk is
  // not broken by more than two invalid pixels in a row.
  bool ContinuesAlong(cv::Point from, cv::Point centre, uint16_t d_from, uint8_t pid, double step_tol,
                      const cv::Rect& full, double walk_m) const {
    cv::Point2d dir(from.x - centre.x, from.y - centre.y);
    if (walk_m < 0) dir = -dir;
    const double len = std::hypot(dir.x, dir.y);
    if (len < 1) return false;
    const int steps = std::clamp(int(std::lround(s_.Pixels(std::abs(walk_m), 0.12 * std::abs(walk_m) / 0.05, d_from))), 3, 60);
    double prev = d_from;
    int gap = 0, valid = 0;
    for (int k = 1; k <= steps; ++k) {
      const cv::Point q(int(std::lround(from.x + dir.x / len * k)), int(std::lround(from.y + dir.y / len * k)));
      if (!full.contains(q)) return false;
      const uint16_t dq = depth_.at<uint16_t>(q);
      const uint8_t lq = labels_.at<uint8_t>(q);
      if (!dq || (lq != pid && lq != 0)) {
        if (++gap > 2) return false;
        continue;
      }
      if (std::abs(double(dq) - prev) > step_tol * (gap + 1)) return false;
      prev = dq;
      gap = 0;
      ++valid;
    }
    return valid * 2 >= steps;
  }

  // Depth holes next to the region join it: a ToF camera loses most pixels along an object's
  // silhouette (mixed returns), and those pixels belong to the hand as often as to the background
  // (internal::AddDepthHoles says which ones are taken).
  void AddEdgeHoles(Region& reg) const {
    if (p_.tight_edges) {
      internal::AddTightEdges(reg.mask, depth_(reg.roi), p_.fill_edge_holes_px);
    } else {
      internal::AddDepthHoles(reg.mask, depth_(reg.roi), p_.fill_edge_holes_px, p_.edge_holes_connectivity);
    }
  }

  void Fuse(Region& reg) const {
    if (skin_color_.empty()) return;
    cv::Mat skin = SkinMaskAtDepth(depth_, frame_.depth_unit_m, frame_.calibration, skin_color_, reg.roi);
    if (p_.fuse.skin_dilate_px > 0) {
      const int k = 2 * p_.fuse.skin_dilate_px + 1;
      cv::dilate(skin, skin, cv::getStructuringElement(cv::MORPH_ELLIPSE, {k, k}));
    }
    cv::Mat fused = reg.mask & skin;
    const int before = cv::countNonZero(reg.mask);
    if (before > 0 && cv::countNonZero(fused) >= p_.fuse.min_kept_fraction * before) reg.mask = fused;
  }

  bool HandLike(const HandObservation& h) const {
    const CandidateParams& cp = p_.candidates;
    if (h.area_px < cp.min_hand_px) return false;
    if (s_.metric) {
      if (std::isfinite(h.area_m2) && (h.area_m2 < cp.min_hand_area_m2 || h.area_m2 > cp.max_hand_area_m2)) return false;
      if (std::isfinite(h.palm_radius_m) && h.palm_radius_m > cp.max_palm_radius_m) return false;
      return true;
    }
    return h.palm_radius_px <= cp.max_palm_radius_fraction * s_.rows;
  }

  // A raised hand is in the upper part of a person (metric, person-sized layers only).
  bool HighEnough(const Person& person, const HandCandidate& cand) const {
    if (!s_.metric || !person.full_size || !std::isfinite(cand.point_m.y)) return true;
    const double y_top = (person.bbox_px.y - s_.k.cy) / s_.k.fy * person.depth_units * s_.unit_m;
    return cand.point_m.y - y_top <= p_.candidates.max_below_top_m;
  }

  // The nearest point of an arm held towards the camera can be the wrist: the sphere around it then
  // holds the forearm on one side and cuts the fingers off on the other. When the region leaves its
  // sphere on the side away from the arm hint (sphere methods, metric depth), the candidate moves
  // from the arm towards the fingers by 40 % of the sphere radius, to the person's valid pixel
  // nearest that point in the image within 5 cm of the candidate's depth.
  std::optional<HandCandidate> AwayFromArm(const HandCandidate& c, const Region& reg) const {
    const bool sphere = p_.method == SegmentMethod::kSphere || p_.method == SegmentMethod::kSphereGrow;
    if (!sphere || !s_.metric || !reg.arm_hint || reg.exits_away_from_arm < kMinExitsAwayFromArm) return std::nullopt;
    const cv::Point2d away = cv::Point2d(c.px) - *reg.arm_hint;
    const double len = std::hypot(away.x, away.y);
    if (!(len > 0)) return std::nullopt;
    const double shift_px = s_.Pixels(0.4 * p_.sphere.radius_m, 0, c.depth_units);
    const cv::Point2d target = cv::Point2d(c.px) + away * (shift_px / len);
    const double tol = s_.Units(0.05, 5);
    const int r = std::max(2, static_cast<int>(std::lround(0.25 * shift_px)));
    const cv::Point t(static_cast<int>(std::lround(target.x)), static_cast<int>(std::lround(target.y)));
    const cv::Rect window = cv::Rect(t.x - r, t.y - r, 2 * r + 1, 2 * r + 1) & cv::Rect(0, 0, depth_.cols, depth_.rows);
    return PixelNearest(c, window, target, [&](int, int, uint16_t d) { return std::abs(d - c.depth_units) <= tol; });
  }

  // The candidate moved to the pixel of `window` nearest `target` in the image (first in scan order
  // among equals) that has a reading, belongs to the candidate's person and passes ok(x, y, depth);
  // nullopt when there is none.
  template <class Ok>
  std::optional<HandCandidate> PixelNearest(const HandCandidate& c, cv::Rect window, cv::Point2d target, Ok ok) const {
    const uint8_t pid = static_cast<uint8_t>(c.person_id);
    const Geometry g{s_};
    double best = 1e300;
    std::optional<HandCandidate> out;
    for (int y = window.y; y < window.br().y; ++y) {
      const uint16_t* d = depth_.ptr<uint16_t>(y);
      const uint8_t* l = labels_.ptr<uint8_t>(y);
      for (int x = window.x; x < window.br().x; ++x) {
        if (!d[x] || l[x] != pid || !ok(x, y, d[x])) continue;
        const double d2 = (x - target.x) * (x - target.x) + (y - target.y) * (y - target.y);
        if (d2 < best) {
          best = d2;
          HandCandidate m = c;
          m.px = {x, y};
          m.depth_units = d[x];
          m.point_m = g.At(x, y, d[x]);
          out = m;
        }
      }
    }
    return out;
  }

  // Cuts out, describes and checks one candidate; the rough region is returned for exclusion.
  std::optional<HandObservation> Describe(const HandCandidate& cand, Region* rough) const {
    Region reg = RegionAround(cand);
    HandCandidate centre = cand;  // the centre of the sphere `reg` was cut from
    if (const auto moved = AwayFromArm(cand, reg)) {
      Region again = RegionAround(*moved);
      if (again.arm_hint) {
        reg = std::move(again);
        centre = *moved;
      }
    }
    LaterPass later;
    std::optional<HandObservation> h = Shape(cand, reg, rough, &later);
    if (!h) return h;
    // The sphere must hold the palm (SphereParams::hold_palm): when it ends in the palm, the hand is
    // cut out again from a sphere moved towards the palm centre. The first cut stands when the second
    // finds no hand, or one that is not the same hand held whole (its mask misses the first palm centre).
    // The reach is measured from the centre of the sphere the hand was cut from, which after the
    // move away from the arm is not the candidate.
    if (const auto held = TowardsPalm(centre, *h)) {
      Region again = RegionAround(*held);
      Region rough_again;
      LaterPass later2;
      std::optional<HandObservation> h2 = Shape(*held, again, rough ? &rough_again : nullptr, &later2);
      const cv::Point pc(int(std::lround(h->palm_center_px.x)), int(std::lround(h->palm_center_px.y)));
      if (h2 && h2->bbox_px.contains(pc) && h2->mask.at<uint8_t>(pc - h2->bbox_px.tl())) {
        if (rough) *rough = std::move(rough_again);
        h = std::move(h2);
        later = std::move(later2);
      }
    }
    if (!later.kept.empty()) {
      h->silhouette = Silhouette(*h, later.roi, later.kept);
      // Not for a stand-in person (a dataset's hand crop): its colour is taken as registered with no
      // calibration, and the ASL crops' colour lies several pixels off the depth.
      if (p_.color_rim.enabled && s_.metric && frame_.has_color() && cand.full_size_person) {
        const internal::RimWrist wrist{h->wrist_found, 0.5 * (h->wrist_a_px + h->wrist_b_px), h->axis_dir};
        internal::ColorRim(h->silhouette, h->bbox_px, later.kept, later.roi, depth_, s_.unit_m, frame_.calibration,
                           frame_.color, wrist, p_.color_rim);
      }
    }
    // The reported centre is the palm mask's, measured for the hand kept only, and set last: the
    // rules above were made with the mask's.
    if (!later.palm_mask.empty()) {
      if (const auto hp = internal::DescribePalm(later.palm_mask, later.roi, Depth(), ShapeFor(cand), later.arm_hint)) {
        h->palm_center_px = hp->palm_center_px;
        h->palm_center_m = hp->palm_center_m;
      }
    }
    return h;
  }

  // What a hand's last steps need, made once its hand is kept (not for a first cut that the
  // palm-holding rule replaces), all in the region's `roi`: the region's kept readings for the
  // silhouette, and for a far palm's second description the region with the palm's edge holes
  // (SegmentationParams::palm_holes_connectivity) and the region's arm hint.
  struct LaterPass {
    cv::Rect roi;
    cv::Mat kept;       // empty = no silhouette
    cv::Mat palm_mask;  // empty = no palm pass (the rule does not apply)
    std::optional<cv::Point2d> arm_hint;
  };

  HandDepth Depth() const { return {depth_, s_.metric ? s_.unit_m : 0.0, s_.k}; }

  // The shape rules for a candidate: a stand-in person (a dataset's hand crop) goes without the
  // wrist's depth cues (HandShapeParams::wrist_crease_m, wrist_step_m). On the ASL crops they moved
  // the cut into the forearm at creases no deeper than the depth's 1 mm steps, and cut at a step on
  // the fingers' side (docs/segmentation.md).
  const HandShapeParams& ShapeFor(const HandCandidate& c) const { return c.full_size_person ? p_.shape : crop_shape_; }

  // The sphere's centre moved so that it holds the palm disc out to the fixed wrist cut
  // (SphereParams::hold_palm; sphere methods, metric depth, person-sized layers), or nullopt when it
  // does already. With c the sphere's centre (the candidate, or where the move away from the arm put
  // it), p the palm centre, r the palm radius and R the sphere's radius, the disc reaches
  // |p - c| + k r from c (k = HandShapeParams::wrist_cut_palm_radii). When that exceeds R by more than SphereParams::hold_palm_min_m, the centre moves from c towards p by
  // the shortfall, to the hand's pixel nearest that point in the image. Moving it all the way to p
  // takes in more forearm than the wrist cut removes (mean IoU 0.852 -> 0.840 on the two-hand set,
  // 0.864 by the shortfall; docs/segmentation.md). A stand-in person (a hand crop) keeps its sphere:
  // it holds the crop's hand already, and moving it took in the background of ASL crops.
  std::optional<HandCandidate> TowardsPalm(const HandCandidate& c, const HandObservation& h) const {
    const bool sphere = p_.method == SegmentMethod::kSphere || p_.method == SegmentMethod::kSphereGrow;
    if (!p_.sphere.hold_palm || !sphere || !s_.metric || !c.full_size_person || !std::isfinite(h.palm_radius_m) ||
        !std::isfinite(h.palm_center_m.z) || !(h.palm_center_m.z > 0))
      return std::nullopt;
    const double dist = cv::norm(h.palm_center_m - c.point_m);
    const double shortfall = dist + p_.shape.wrist_cut_palm_radii * h.palm_radius_m - p_.sphere.radius_m;
    if (!(shortfall > p_.sphere.hold_palm_min_m) || !(dist > 0)) return std::nullopt;
    const cv::Point3d t = c.point_m + (h.palm_center_m - c.point_m) * std::min(1.0, shortfall / dist);
    if (!(t.z > 0)) return std::nullopt;
    const cv::Point2d target(s_.k.fx * t.x / t.z + s_.k.cx, s_.k.fy * t.y / t.z + s_.k.cy);
    return PixelNearest(c, h.bbox_px, target,
                        [&](int x, int y, uint16_t) { return h.mask.at<uint8_t>(y - h.bbox_px.y, x - h.bbox_px.x) != 0; });
  }

  // The region's edge holes, fusion, checks and shape: the hand of one region, or nullopt. With
  // `later`, what the silhouette and a far palm's second description need is put there.
  std::optional<HandObservation> Shape(const HandCandidate& cand, Region& reg, Region* rough, LaterPass* later) const {
    const bool silhouette = p_.tight_silhouette && !p_.tight_edges && p_.fill_edge_holes_px > 0;
    const bool own_palm = !p_.tight_edges && p_.fill_edge_holes_px > 0 &&
                          p_.palm_holes_connectivity != p_.edge_holes_connectivity;
    cv::Mat kept_only;  // the region before its edge holes join (for the silhouette and the palm)
    if (silhouette || own_palm) kept_only = reg.mask.clone();
    AddEdgeHoles(reg);
    Fuse(reg);
    if (cv::countNonZero(reg.mask) < p_.candidates.min_hand_px) return std::nullopt;
    if (rough) *rough = reg;
    // A hand leaves its region of interest through the forearm only; a torso or a wall all around.
    // (Not for a stand-in person such as a hand crop, whose hand fills the frame.)
    if (cand.full_size_person && p_.method != SegmentMethod::kGrow && reg.exit_sectors > p_.candidates.max_exit_sectors)
      return std::nullopt;
    std::optional<HandObservation> h = DescribeHand(reg.mask, reg.roi, Depth(), ShapeFor(cand), reg.arm_hint);
    if (rough) *rough = reg;
    if (!h || !HandLike(*h)) return std::nullopt;
    h->person_id = cand.person_id;
    if (!later) return h;
    later->roi = reg.roi;
    later->arm_hint = reg.arm_hint;
    if (own_palm && h->palm_radius_px < p_.palm_holes_max_radius_px) {
      // The region with the palm's edge holes, within the (fused) mask.
      later->palm_mask = silhouette ? kept_only.clone() : kept_only;
      internal::AddDepthHoles(later->palm_mask, depth_(reg.roi), p_.fill_edge_holes_px, p_.palm_holes_connectivity);
      later->palm_mask &= reg.mask;
    }
    if (silhouette) later->kept = std::move(kept_only);
    return h;
  }

  // The hand's mask with its rim decided by the rim rule (internal::AddRimPixels): a depth hole of
  // the mask stays only where the rule takes it, so the every-hole rule's ring and the holes the
  // closing swept into the mask go; a flying pixel the rule takes in next to the mask joins.
  // `kept` is the region's pixels with a reading, in `roi`. The rule runs over the hand's box grown
  // by the one pixel its neighbourhoods reach. (Putting back the hole pockets the silhouette
  // encloses was measured and dropped: on the synthetic sets they are gaps between fingers more
  // often than lost patches of the hand.)
  cv::Mat Silhouette(const HandObservation& h, cv::Rect roi, const cv::Mat& kept) const {
    const cv::Rect in_roi = h.bbox_px - roi.tl();
    const cv::Rect grown = cv::Rect(in_roi.x - 1, in_roi.y - 1, in_roi.width + 2, in_roi.height + 2) &
                           cv::Rect(0, 0, roi.width, roi.height);
    cv::Mat ruled = kept(grown).clone();  // the region's kept pixels, then what the rim rule adds
    internal::AddRimPixels(ruled, depth_(grown + roi.tl()));
    const cv::Mat k = kept(in_roi), t = ruled(in_roi - grown.tl()), depth = depth_(h.bbox_px);
    cv::Mat touching;
    cv::dilate(h.mask, touching, cv::Mat(3, 3, CV_8UC1, cv::Scalar(1)));
    cv::Mat out = h.mask.clone();
    for (int r = 0; r < out.rows; ++r) {
      uint8_t* o = out.ptr<uint8_t>(r);
      const uint8_t* kr = k.ptr<uint8_t>(r);
      const uint8_t* tr = t.ptr<uint8_t>(r);
      const uint8_t* n = touching.ptr<uint8_t>(r);
      const uint16_t* d = depth.ptr<uint16_t>(r);
      for (int c = 0; c < out.cols; ++c) {
        if (o[c] && !tr[c] && d[c] == 0) o[c] = 0;                    // a hole the rule leaves out
        else if (!o[c] && n[c] && tr[c] && !kr[c] && d[c] != 0) o[c] = 255;  // a flying pixel it takes in
      }
    }
    return out;
  }

  // Body centre: centroid of the person's pixels near its median depth (every second row and
  // column), made once per person view.
  const std::optional<cv::Point3d>& BodyCentre(const PersonView& v) const {
    if (v.body_made) return v.body;
    v.body_made = true;
    const Person& person = *v.person;
    const Geometry g{s_};
    cv::Point3d sum(0, 0, 0);
    int nb = 0;
    const double band = s_.Units(0.15, 10);
    for (int r = 0; r < v.robust.rows; r += 2) {
      const uint16_t* d = v.robust.ptr<uint16_t>(r);
      for (int c = 0; c < v.robust.cols; c += 2) {
        if (!d[c] || std::abs(d[c] - person.depth_units) > band) continue;
        sum += g.At(c + person.bbox_px.x, r + person.bbox_px.y, d[c]);
        ++nb;
      }
    }
    if (nb > 0) v.body = sum * (1.0 / nb);
    return v.body;
  }

  // The nearest point of an arm reaching towards the camera can be its elbow or forearm. The hand
  // is the arm's end: the point of the candidate's front part (pixels in front of the body) farthest
  // from the body's centre. When that end is clearly farther out than the candidate, the candidate
  // moves there and then inwards by mean shift (3D, sphere radius), to the middle of the hand.
  void ToArmEnd(const PersonView& v, HandCandidate& cand) const {
    const Person& person = *v.person;
    const CandidateParams& cp = p_.candidates;
    const double prot = s_.Units(cp.second_protrusion_m, cp.min_protrusion_units);
    const double threshold = person.depth_units - prot;
    const cv::Point f = cand.px - person.bbox_px.tl();
    const uint16_t df = v.robust.at<uint16_t>(f);
    if (!(df > 0 && df < threshold)) return;
    const FrontParts& cc = FrontComponents(v, threshold);
    const int own = cc.At(f);
    if (own <= 0) return;
    // The loops over the component visit only its box (the same pixels, in the same order).
    const cv::Rect own_box = cv::boundingRect(cc.labels == own) + cc.roi.tl();
    const Geometry g{s_};
    const std::optional<cv::Point3d> body_centre = BodyCentre(v);
    if (!body_centre) return;
    const cv::Point3d body = *body_centre;
    double far2 = -1;
    cv::Point far_px;
    for (int r = own_box.y; r < own_box.br().y; ++r) {
      const int* l = cc.Row(r);
      const uint16_t* d = v.robust.ptr<uint16_t>(r);
      for (int c = own_box.x; c < own_box.br().x; ++c) {
        if (l[c - cc.roi.x] != own || !d[c]) continue;
        const cv::Point3d q = g.At(c + person.bbox_px.x, r + person.bbox_px.y, d[c]) - body;
        if (q.dot(q) > far2) {
          far2 = q.dot(q);
          far_px = {c, r};
        }
      }
    }
    const double cand_dist = cv::norm(cand.point_m - body);
    if (far2 < 0 || std::sqrt(far2) - cand_dist < cp.arm_end_gap_m) return;
    cv::Point3d centre = g.At(far_px.x + person.bbox_px.x, far_px.y + person.bbox_px.y, v.robust.at<uint16_t>(far_px));
    const double R = 0.6 * p_.sphere.radius_m, R2 = R * R;
    for (int it = 0; it < 3; ++it) {
      cv::Point3d sum(0, 0, 0);
      int n = 0;
      for (int r = own_box.y; r < own_box.br().y; ++r) {
        const int* l = cc.Row(r);
        const uint16_t* d = v.robust.ptr<uint16_t>(r);
        for (int c = own_box.x; c < own_box.br().x; ++c) {
          if (l[c - cc.roi.x] != own || !d[c]) continue;
          const cv::Point3d q = g.At(c + person.bbox_px.x, r + person.bbox_px.y, d[c]);
          if ((q - centre).dot(q - centre) <= R2) {
            sum += q;
            ++n;
          }
        }
      }
      if (n == 0) break;
      centre = sum * (1.0 / n);
    }
    // The component pixel nearest the centre becomes the candidate.
    double best = 1e18;
    for (int r = own_box.y; r < own_box.br().y; ++r) {
      const int* l = cc.Row(r);
      const uint16_t* d = v.robust.ptr<uint16_t>(r);
      for (int c = own_box.x; c < own_box.br().x; ++c) {
        if (l[c - cc.roi.x] != own || !d[c]) continue;
        const cv::Point3d q = g.At(c + person.bbox_px.x, r + person.bbox_px.y, d[c]) - centre;
        if (q.dot(q) < best) {
          best = q.dot(q);
          cand.px = cv::Point(c, r) + person.bbox_px.tl();
          cand.depth_units = d[c];
          cand.point_m = q + centre;
        }
      }
    }
  }

  // The image box (in `bbox` coordinates, within it) holding every pixel within a ball around the
  // candidate: metric, of `radius_m`, from the corners of the ball's x/z and y/z ranges (x/z is
  // monotone in x and z over a box with z > 0); relative, the disc of `radius_px` pixels. The whole
  // box when the ball reaches the camera.
  cv::Rect BallWindow(const HandCandidate& c, const cv::Rect& bbox, double radius_m, double radius_px) const {
    const cv::Rect whole(0, 0, bbox.width, bbox.height);
    if (!s_.metric) {
      const int r = int(std::ceil(radius_px)) + 1;
      return cv::Rect(c.px.x - bbox.x - r, c.px.y - bbox.y - r, 2 * r + 1, 2 * r + 1) & whole;
    }
    const double R = radius_m;
    const cv::Point3d& q = c.point_m;
    if (!(q.z - R > 1e-3)) return whole;
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (double dz : {-R, R}) {
      for (double dv : {-R, R}) {
        x0 = std::min(x0, (q.x + dv) / (q.z + dz));
        x1 = std::max(x1, (q.x + dv) / (q.z + dz));
        y0 = std::min(y0, (q.y + dv) / (q.z + dz));
        y1 = std::max(y1, (q.y + dv) / (q.z + dz));
      }
    }
    const int c0 = int(std::floor(x0 * s_.k.fx + s_.k.cx)) - 1, c1 = int(std::ceil(x1 * s_.k.fx + s_.k.cx)) + 1;
    const int r0 = int(std::floor(y0 * s_.k.fy + s_.k.cy)) - 1, r1 = int(std::ceil(y1 * s_.k.fy + s_.k.cy)) + 1;
    const cv::Rect img(c0 - bbox.x, r0 - bbox.y, c1 - c0 + 1, r1 - r0 + 1);
    return img & whole;
  }

  // Whether a pixel of `front` (the first hand's front part, covering `roi` of the person's box)
  // lies within CandidateParams::second_shadow_m of candidate c in the image (at its depth) and at
  // least that much nearer the camera: c is just behind the first hand or its forearm. Metric depth.
  bool BehindFront(const PersonView& view, const cv::Mat& front, cv::Rect roi, const HandCandidate& c) const {
    const double radius_m = p_.candidates.second_shadow_m;
    const int rp = std::max(1, int(std::lround(s_.Pixels(radius_m, 0.01, c.depth_units))));
    const cv::Point q = c.px - view.person->bbox_px.tl();
    const double limit = c.depth_units - s_.Units(radius_m, 3);
    const cv::Rect box = cv::Rect(q.x - rp, q.y - rp, 2 * rp + 1, 2 * rp + 1) & roi;
    for (int r = box.y; r < box.br().y; ++r) {
      const uint16_t* d = view.robust.ptr<uint16_t>(r);
      const uint8_t* m = front.ptr<uint8_t>(r - roi.y);
      for (int col = box.x; col < box.br().x; ++col) {
        const int dr = r - q.y, dc = col - q.x;
        if (m[col - roi.x] && d[col] && d[col] < limit && dr * dr + dc * dc <= rp * rp) return true;
      }
    }
    return false;
  }

  void HandsOfPerson(const Person& person, SegmentationResult& out) {
    const PersonView view = MakeView(person);
    const cv::Mat skin = SkinOfPerson(person);
    const CandidateParams& cp = p_.candidates;
    // Relative depth has no metric size test, so a person-sized layer's hands must stand out in front.
    const bool need_front = person.full_size && !s_.metric;
    // The nearest point is not always a hand (a leaning body, a knee): when its region is not
    // hand-like, the region is excluded and the next nearest point is tried.
    cv::Mat tried(view.robust.size(), CV_8UC1, cv::Scalar(0));
    std::optional<HandCandidate> first;
    Region rough;
    std::optional<HandObservation> h1;
    for (int attempt = 0; attempt < cp.max_attempts && !h1; ++attempt) {
      first = Nearest(view, attempt ? tried : cv::Mat(), skin, need_front);
      if (!first) return;
      if (attempt == 0 && s_.metric && person.full_size && skin.empty()) ToArmEnd(view, *first);
      rough = Region{};
      if (HighEnough(person, *first)) h1 = Describe(*first, &rough);
      if (h1) break;
      const double rpx = s_.Pixels(cp.separation_m * 0.5, cp.separation_fraction * 0.5, first->depth_units);
      cv::circle(tried, first->px - person.bbox_px.tl(), std::max(3, int(rpx)), cv::Scalar(255), cv::FILLED);
      if (!rough.mask.empty()) {
        const cv::Rect in_box = rough.roi & person.bbox_px;
        if (!in_box.empty()) tried(in_box - person.bbox_px.tl()) |= rough.mask(in_box - rough.roi.tl());
      }
    }
    if (!first) return;
    if (h1) {
      out.hands.push_back(std::move(*h1));
      out.candidates.push_back(*first);
    }
    if (cp.max_hands_per_person < 2 || !person.full_size) return;
    if (!s_.metric && cp.max_hands_per_person_relative < 2) return;
    // The second hand: nearest point in front of the body, outside a sphere around the first, and
    // not in the front part (hand and forearm) the first belongs to.
    cv::Mat excluded(view.robust.size(), CV_8UC1, cv::Scalar(0));
    const double protrusion = s_.Units(cp.min_protrusion_m, cp.min_protrusion_units);
    const double second_protrusion = s_.Units(cp.second_protrusion_m, cp.min_protrusion_units);
    // The first hand's front part (hand and forearm, small gaps closed).
    const FrontParts& cc = FrontComponents(view, person.depth_units - std::min(protrusion, second_protrusion));
    const cv::Point f = first->px - person.bbox_px.tl();
    cv::Mat own_front;  // the first hand's front part alone, over cc.roi (empty: none)
    if (const int own = cc.At(f); own > 0) {
      own_front = cc.labels == own;
      excluded(cc.roi).setTo(255, own_front);
    }
    {
      // The first hand's arm: grown from it over smooth depth, within the arm radius.
      const double step = s_.Units(p_.grow.step_m, p_.grow.step_units);
      const double arm2 = cp.arm_exclusion_m * cp.arm_exclusion_m;
      const double arm_px = cp.separation_fraction * 1.5 * s_.rows;
      const Geometry g0{s_};
      cv::Mat flood(view.robust.rows + 2, view.robust.cols + 2, CV_8UC1, cv::Scalar(1));
      // Only pixels within the arm radius can join: the image box of that ball (of that disc,
      // relative), in box coordinates; the per-pixel test below decides within it.
      const cv::Rect win = BallWindow(*first, person.bbox_px, cp.arm_exclusion_m, arm_px);
      for (int r = win.y; r < win.br().y; ++r) {
        const uint16_t* d = view.robust.ptr<uint16_t>(r);
        uint8_t* m = flood.ptr<uint8_t>(r + 1) + 1;
        for (int c = win.x; c < win.br().x; ++c) {
          if (!d[c]) continue;
          if (s_.metric) {
            const cv::Point3d q = g0.At(c + person.bbox_px.x, r + person.bbox_px.y, d[c]) - first->point_m;
            if (q.dot(q) > arm2) continue;
          } else if ((r - f.y) * (r - f.y) + (c - f.x) * (c - f.x) > arm_px * arm_px) {
            continue;
          }
          m[c] = 0;
        }
      }
      if (!flood.at<uint8_t>(f.y + 1, f.x + 1)) {
        cv::Mat fd;
        view.robust.convertTo(fd, CV_32F);
        cv::floodFill(fd, flood, f, cv::Scalar(0), nullptr, cv::Scalar(step), cv::Scalar(step),
                      8 | cv::FLOODFILL_MASK_ONLY | (255 << 8));
        excluded.setTo(255, flood(cv::Rect(1, 1, view.robust.cols, view.robust.rows)) == 255);
      }
    }
    if (!rough.mask.empty()) {
      const cv::Rect in_box = rough.roi & person.bbox_px;
      if (!in_box.empty()) {
        excluded(in_box - person.bbox_px.tl()) |= rough.mask(in_box - rough.roi.tl());
      }
    }
    const Geometry g{s_};
    const double sep_px = cp.separation_fraction * s_.rows;
    const double sep2 = cp.separation_m * cp.separation_m;
    // Pixels the second search passes over anyway (not in front by second_protrusion, the same
    // test as Nearest's) need no mark.
    const double max_d2 = person.depth_units - second_protrusion;
    const int limit2 = max_d2 >= 65535.0 ? 65535 : int(std::floor(max_d2));  // d > max_d2 <=> d > limit2
    // Only pixels within the separation of the first hand are marked: the image box of that ball.
    const cv::Rect sep_win = BallWindow(*first, person.bbox_px, cp.separation_m, sep_px);
    for (int r = sep_win.y; r < sep_win.br().y; ++r) {
      const uint16_t* d = view.robust.ptr<uint16_t>(r);
      uint8_t* e = excluded.ptr<uint8_t>(r);
      for (int c = sep_win.x; c < sep_win.br().x; ++c) {
        if (!d[c] || e[c] || d[c] > limit2) continue;
        if (s_.metric) {
          const cv::Point3d q = g.At(c + person.bbox_px.x, r + person.bbox_px.y, d[c]) - first->point_m;
          if (q.dot(q) < sep2) e[c] = 255;
        } else {
          const double dr = r - f.y, dc = c - f.x;
          if (dr * dr + dc * dc < sep_px * sep_px) e[c] = 255;
        }
      }
    }
    std::optional<HandCandidate> second = Nearest(view, excluded, skin, true, second_protrusion);
    // Not just behind the first hand's front part: the nearest point left beside a forearm is often
    // the forearm's own rim (its readings too noisy to join the front part) or the upper arm and
    // elbow behind it (`synth --seed 7 --hands 1 --people 1`, frames 13, 16, 185, 187, 193), and
    // the region around it passed as a hand. Such a person has no second hand. (Trying the next
    // nearest point instead found no hand more on the twelve sets of docs/segmentation.md, and one
    // more false one.)
    if (second && s_.metric && !own_front.empty() && cp.second_shadow_m > 0 &&
        BehindFront(view, own_front, cc.roi, *second))
      second.reset();
    // The second hand's nearest point can be its forearm too (a hand raised beside the head, the
    // forearm leaning towards the camera): the same move to the arm's end as the first's. Its front
    // part is not the first hand's (that one is excluded above), so the end is not the first hand.
    if (second && s_.metric && skin.empty()) ToArmEnd(view, *second);
    if (!second || !HighEnough(person, *second)) return;
    std::optional<HandObservation> h2 = Describe(*second, nullptr);
    if (!h2) return;
    // Not the same hand again.
    for (const HandObservation& o : out.hands) {
      const cv::Rect inter = o.bbox_px & h2->bbox_px;
      if (inter.empty()) continue;
      const int common = cv::countNonZero(o.mask(inter - o.bbox_px.tl()) & h2->mask(inter - h2->bbox_px.tl()));
      if (common > 0.3 * std::min(o.area_px, h2->area_px)) return;
    }
    out.hands.push_back(std::move(*h2));
    out.candidates.push_back(*second);
  }

  const SegmentationParams& p_;
  const RgbdFrame& frame_;
  const cv::Mat& depth_;
  const cv::Mat& skin_color_;
  DepthScale s_;
  HandShapeParams crop_shape_;  // p_.shape for a stand-in person (ShapeFor)
  cv::Mat labels_;
};

void CheckFrame(const RgbdFrame& frame, const char* fn) {
  internal::RequireType(frame.depth, CV_16UC1, fn, "frame.depth");
  if (frame.depth_unit_m > 0) {
    internal::RequireSize(frame.depth, frame.calibration.depth.size(), fn, "frame.depth",
                          "frame.calibration.depth");
    ThrowIfInvalid(frame.calibration.depth.Validate("frame.calibration.depth"), fn);
  }
}

// Relative depth carries no usable intrinsics; the pixel-only code paths need just the size.
RgbdFrame WithIntrinsics(const RgbdFrame& frame) {
  RgbdFrame f = frame;
  if (f.calibration.depth.size() != f.depth.size() || !(f.calibration.depth.fx > 0)) {
    f.calibration = GenericCalibration(f.depth.size(), f.color.empty() ? f.depth.size() : f.color.size(),
                                       f.depth_unit_m > 0 ? f.depth_unit_m : 0.001);
  }
  return f;
}

}  // namespace

std::vector<Person> SegmentPeople(const cv::Mat& depth, double depth_unit_m, const CameraIntrinsics& k,
                                  const SegmentationParams& params) {
  internal::RequireType(depth, CV_16UC1, "SegmentPeople", "depth");
  ThrowIfInvalid(params.Validate(), "SegmentPeople");
  DepthScale s;
  s.metric = depth_unit_m > 0;
  s.unit_m = depth_unit_m;
  s.k = k;
  s.rows = depth.rows;
  if (s.metric) {
    internal::RequireSize(depth, k.size(), "SegmentPeople", "depth", "the intrinsics");
    ThrowIfInvalid(k.Validate("k"), "SegmentPeople");
  }
  return internal::FindPeople(depth, s, params).people;
}

HandSegmenter::HandSegmenter(const SegmentationParams& params) : params_(params) {
  ThrowIfInvalid(params_.Validate(), "HandSegmenter");
}

SegmentationResult HandSegmenter::Segment(const RgbdFrame& frame, const cv::Mat& skin_mask_color) const {
  CheckFrame(frame, "HandSegmenter::Segment");
  if (!skin_mask_color.empty()) {
    internal::RequireType(skin_mask_color, CV_8UC1, "HandSegmenter::Segment", "skin_mask_color");
    if (frame.depth_unit_m > 0)
      internal::RequireSize(skin_mask_color, frame.calibration.color.size(), "HandSegmenter::Segment",
                            "skin_mask_color", "frame.calibration.color");
  }
  if (frame.depth_unit_m > 0) {
    Segmentation seg(params_, frame, skin_mask_color);
    return seg.Run();
  }
  const RgbdFrame f = WithIntrinsics(frame);
  Segmentation seg(params_, f, skin_mask_color);
  return seg.Run();
}

}  // namespace rgbdhand
