#pragma once

/// \file skeleton_eval.h
/// Scoring skeletons against synthetic ground truth (issue 11; `rgbdhand eval skeleton`,
/// docs/skeleton.md): people found, per-joint 3D error, hands tied to the right person and side.
///
///   SkeletonEvaluator ev;
///   for each frame: ev.Add(truth, truth_person_mask, truth_hand_mask, seg, skeletons, ms);
///   SkeletonEvalReport r = ev.Report();

#include <array>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/body_joint.h"
#include "rgbdhand/ground_truth.h"
#include "rgbdhand/segmentation.h"
#include "rgbdhand/skeleton.h"

namespace rgbdhand {

struct SkeletonEvalParams {
  int min_person_px = 400;     ///< True people with fewer mask pixels are not counted; >= 1.
  double min_person_iou = 0.3; ///< A found person matches a true one at this mask IoU; (0, 1].
  double min_hand_overlap = 0.5;  ///< A segmented hand is a true hand when this fraction of its mask
                                  ///< lies on that hand's true mask; (0, 1].
  std::vector<std::string> Validate() const;
};

struct JointErrorStats {
  int visible = 0;    ///< True joints visible on matched people.
  int found = 0;      ///< Of those, estimated (confidence > 0) with a metric position.
  double median_m = 0, p90_m = 0, mean_m = 0;  ///< 3D error over the found ones (0 when none).
};

struct SkeletonEvalReport {
  int frames = 0;
  int people_truth = 0;   ///< True people counted (mask >= min_person_px).
  int people_found = 0;   ///< Matched by a skeleton.
  int people_false = 0;   ///< Skeletons matching no true person.
  std::array<JointErrorStats, kBodyJointCount> joints{};  ///< Indexed by BodyJoint.
  int hands_truth = 0;        ///< True hands with a visible mask.
  int hands_matched = 0;      ///< Segmented hands that are a true hand (the ones scored below).
  int hands_right_person = 0; ///< Assigned to the skeleton of the true hand's person.
  int hands_right_side = 0;   ///< And to the right side of that person.
  int hands_with_arm = 0;     ///< With an arm direction (an elbow was found).
  double arm_direction_median_deg = 0;  ///< Angle between the estimated and the true elbow-to-hand
                                        ///< direction, over hands_with_arm of the right person.
  double ms_per_person_median = 0, ms_per_person_p90 = 0;  ///< Skeleton time / people of the frame.
  /// People found by the number of true people in the frame (index 1..6; 0 unused).
  std::array<int, 7> people_truth_by_count{}, people_found_by_count{};

  double people_found_rate() const { return people_truth ? double(people_found) / people_truth : 0; }
  double hands_right_person_rate() const { return hands_matched ? double(hands_right_person) / hands_matched : 0; }
};

class SkeletonEvaluator {
 public:
  /// \throws InvalidArgument on invalid params.
  explicit SkeletonEvaluator(const SkeletonEvalParams& params = {});
  /// \param truth_person_mask, truth_hand_mask  CV_8UC1 at depth size (ids; SynthFrame::person_mask
  ///        and hand_mask). \param skeleton_ms  time the estimator took on this frame.
  /// \throws InvalidArgument on a size or type mismatch.
  void Add(const FrameGroundTruth& truth, const cv::Mat& truth_person_mask, const cv::Mat& truth_hand_mask,
           const SegmentationResult& seg, const SkeletonResult& skeletons, double skeleton_ms);
  SkeletonEvalReport Report() const;

 private:
  SkeletonEvalParams params_;
  SkeletonEvalReport counts_;
  std::array<std::vector<double>, kBodyJointCount> errors_;
  std::vector<double> arm_errors_deg_;
  std::vector<double> ms_per_person_;
};

}  // namespace rgbdhand
