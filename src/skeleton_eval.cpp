// Scoring skeletons against synthetic ground truth (issue 11).

#include "rgbdhand/skeleton_eval.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "rgbdhand/error.h"

namespace rgbdhand {

namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::floor(q * static_cast<double>(v.size() - 1) + 0.5)));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

void CheckMask(const cv::Mat& m, cv::Size size, const char* what) {
  if (m.type() != CV_8UC1) throw InvalidArgument(std::string("SkeletonEvaluator::Add: ") + what + " must be CV_8UC1");
  if (m.size() != size)
    throw InvalidArgument(std::string("SkeletonEvaluator::Add: ") + what + " size differs from the segmentation's");
}

/// Pixels of each true id under a mask placed at `bbox` (id -> count).
std::map<int, int> IdsUnder(const cv::Mat& ids, const cv::Mat& mask, const cv::Rect& bbox) {
  std::map<int, int> out;
  const cv::Rect r = bbox & cv::Rect(0, 0, ids.cols, ids.rows);
  for (int y = r.y; y < r.y + r.height; ++y) {
    const uchar* m = mask.ptr<uchar>(y - bbox.y);
    const uchar* t = ids.ptr<uchar>(y);
    for (int x = r.x; x < r.x + r.width; ++x)
      if (m[x - bbox.x] && t[x]) ++out[t[x]];
  }
  return out;
}

bool Finite(const cv::Point3d& p) { return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z); }

}  // namespace

std::vector<std::string> SkeletonEvalParams::Validate() const {
  std::vector<std::string> out;
  if (min_person_px < 1) out.push_back("min_person_px must be >= 1");
  if (!(min_person_iou > 0 && min_person_iou <= 1)) out.push_back("min_person_iou must be in (0, 1]");
  if (!(min_hand_overlap > 0 && min_hand_overlap <= 1)) out.push_back("min_hand_overlap must be in (0, 1]");
  return out;
}

SkeletonEvaluator::SkeletonEvaluator(const SkeletonEvalParams& params) : params_(params) {
  ThrowIfInvalid(params.Validate(), "SkeletonEvaluator");
}

void SkeletonEvaluator::Add(const FrameGroundTruth& truth, const cv::Mat& truth_person_mask,
                            const cv::Mat& truth_hand_mask, const SegmentationResult& seg,
                            const SkeletonResult& skeletons, double skeleton_ms) {
  if (seg.person_labels.empty()) throw InvalidArgument("SkeletonEvaluator::Add: the segmentation has no person_labels");
  const cv::Size size = seg.person_labels.size();
  CheckMask(truth_person_mask, size, "truth_person_mask");
  CheckMask(truth_hand_mask, size, "truth_hand_mask");
  ++counts_.frames;

  // True people counted, with their mask areas (counted here, so the masks decide).
  std::map<int, int> truth_area;
  for (int y = 0; y < truth_person_mask.rows; ++y) {
    const uchar* t = truth_person_mask.ptr<uchar>(y);
    for (int x = 0; x < truth_person_mask.cols; ++x)
      if (t[x]) ++truth_area[t[x]];
  }
  std::map<int, const PersonGroundTruth*> truth_people;
  for (const PersonGroundTruth& p : truth.people) {
    const auto it = truth_area.find(p.id);
    if (it != truth_area.end() && it->second >= params_.min_person_px) truth_people[p.id] = &p;
  }
  const int n_truth = static_cast<int>(truth_people.size());
  counts_.people_truth += n_truth;
  if (n_truth >= 1 && n_truth <= 6) counts_.people_truth_by_count[n_truth] += n_truth;

  // Found person -> true person by mask IoU, greedily from the best pair.
  struct Pair { double iou; int found_id; int truth_id; };
  std::vector<Pair> pairs;
  for (const Person& p : seg.people) {
    for (const auto& [id, overlap] : IdsUnder(truth_person_mask, p.mask, p.bbox_px)) {
      if (!truth_people.count(id)) continue;
      const double iou = overlap / double(p.area_px + truth_area[id] - overlap);
      if (iou >= params_.min_person_iou) pairs.push_back({iou, p.id, id});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    return a.iou != b.iou ? a.iou > b.iou : (a.found_id != b.found_id ? a.found_id < b.found_id : a.truth_id < b.truth_id);
  });
  std::map<int, int> found_to_truth;
  std::map<int, int> truth_to_found;
  for (const Pair& pr : pairs) {
    if (found_to_truth.count(pr.found_id) || truth_to_found.count(pr.truth_id)) continue;
    found_to_truth[pr.found_id] = pr.truth_id;
    truth_to_found[pr.truth_id] = pr.found_id;
  }

  // Joints of the skeletons of matched people.
  for (const Skeleton& s : skeletons.skeletons) {
    const auto it = found_to_truth.find(s.person_id);
    if (it == found_to_truth.end()) {
      ++counts_.people_false;
      continue;
    }
    ++counts_.people_found;
    if (n_truth >= 1 && n_truth <= 6) ++counts_.people_found_by_count[n_truth];
    const PersonGroundTruth& t = *truth_people.at(it->second);
    for (int j = 0; j < kBodyJointCount; ++j) {
      const JointGroundTruth& tj = t.joints[static_cast<size_t>(j)];
      if (!tj.visible) continue;
      JointErrorStats& st = counts_.joints[static_cast<size_t>(j)];
      ++st.visible;
      const JointEstimate& e = s.joints[static_cast<size_t>(j)];
      if (!e.found() || !Finite(e.m)) continue;
      ++st.found;
      errors_[static_cast<size_t>(j)].push_back(cv::norm(cv::Vec3d(e.m.x, e.m.y, e.m.z) - tj.position_m));
    }
  }
  // People of the segmentation without a skeleton count as not found: nothing to add.

  // Hands: each segmented hand that is a true hand, and the person and side it was given.
  for (const HandGroundTruth& h : truth.hands)
    if (h.mask_area_px > 0) ++counts_.hands_truth;
  std::map<int, const HandGroundTruth*> truth_hands;
  for (const HandGroundTruth& h : truth.hands) truth_hands[h.id] = &h;
  for (size_t i = 0; i < seg.hands.size(); ++i) {
    const HandObservation& hand = seg.hands[i];
    if (hand.mask.empty() || hand.area_px <= 0) continue;
    int best_id = 0, best = 0;
    for (const auto& [id, n] : IdsUnder(truth_hand_mask, hand.mask, hand.bbox_px))
      if (n > best) best = n, best_id = id;
    if (best_id == 0 || best < params_.min_hand_overlap * hand.area_px || !truth_hands.count(best_id)) continue;
    const HandGroundTruth& th = *truth_hands.at(best_id);
    ++counts_.hands_matched;
    const HandAssignment* a = nullptr;
    for (const HandAssignment& x : skeletons.hands)
      if (x.hand_id == hand.id) a = &x;
    if (!a || a->person_id == 0) continue;
    const auto it = found_to_truth.find(a->person_id);
    if (it == found_to_truth.end() || it->second != th.person_id) continue;
    ++counts_.hands_right_person;
    if (a->side != th.side) continue;
    ++counts_.hands_right_side;
    if (!std::isfinite(a->arm_direction[0])) continue;
    ++counts_.hands_with_arm;
    const auto tp = truth_people.find(th.person_id);
    if (tp == truth_people.end()) continue;
    const bool left = th.side == HandSide::kLeft;
    const cv::Vec3d elbow = tp->second->joints[static_cast<size_t>(left ? BodyJoint::kLeftElbow : BodyJoint::kRightElbow)].position_m;
    const cv::Vec3d palm = tp->second->joints[static_cast<size_t>(left ? BodyJoint::kLeftHand : BodyJoint::kRightHand)].position_m;
    const cv::Vec3d d = palm - elbow;
    const double n = cv::norm(d);
    if (n < 1e-9) continue;
    const double c = std::clamp(a->arm_direction.dot(d / n), -1.0, 1.0);
    arm_errors_deg_.push_back(std::acos(c) * 180.0 / CV_PI);
  }

  if (!seg.people.empty()) ms_per_person_.push_back(skeleton_ms / static_cast<double>(seg.people.size()));
}

SkeletonEvalReport SkeletonEvaluator::Report() const {
  SkeletonEvalReport r = counts_;
  for (int j = 0; j < kBodyJointCount; ++j) {
    const std::vector<double>& e = errors_[static_cast<size_t>(j)];
    JointErrorStats& st = r.joints[static_cast<size_t>(j)];
    st.median_m = Quantile(e, 0.5);
    st.p90_m = Quantile(e, 0.9);
    double sum = 0;
    for (double v : e) sum += v;
    st.mean_m = e.empty() ? 0 : sum / static_cast<double>(e.size());
  }
  r.arm_direction_median_deg = Quantile(arm_errors_deg_, 0.5);
  r.ms_per_person_median = Quantile(ms_per_person_, 0.5);
  r.ms_per_person_p90 = Quantile(ms_per_person_, 0.9);
  return r;
}

}  // namespace rgbdhand
