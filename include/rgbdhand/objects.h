#pragma once

/// \file objects.h
/// Objects held in the hand (issue 9; docs/objects.md): the object's region next to a segmented hand,
/// its centre and distance from the camera, and its category by HOG features and a linear SVM.
///
///   ObjectContext ctx{depth, depth_unit_m, calibration.depth, skin_at_depth};
///   std::optional<DetectedObject> obj = SegmentHeldObject(ctx, hand, params.segment);
///   if (obj) classifier.Classify(ctx, *obj);    // obj->category, obj->confidence
///
/// Target rgbdhand (no file access); model files are read and written by object_model_io.h.

#include <memory>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/hand.h"
#include "rgbdhand/object_category.h"

namespace rgbdhand {

/// What the object stage sees of a frame. Views, not copies; they must outlive the call.
struct ObjectContext {
  const cv::Mat& depth;      ///< CV_16UC1 at intrinsics' size, 0 = invalid.
  double depth_unit_m = 0;   ///< > 0 (objects need metric depth).
  const CameraIntrinsics& intrinsics;  ///< Depth camera.
  /// Optional CV_8UC1 at depth size, non-zero = skin (SkinMaskAtDepth); empty = none. With it, skin
  /// pixels are the hand's and the hand mask's non-skin pixels may be the object's.
  cv::Mat skin_at_depth;
  /// Optional CV_8UC3 BGR colour sampled at depth size (ColorAtDepth); empty = none. Used only by
  /// features that ask for colour edges.
  cv::Mat color_at_depth;
  /// Optional colour frame with its camera and the depth-to-colour transform (PointingColorOf(frame));
  /// empty image = none. Used by the colour-context channel (ObjectFeatureParams::color_channel),
  /// which looks beyond the depth region: a mug's handle turned away from the camera has no valid
  /// depth (the sensor's edge holes) but shows in colour.
  ColorView color{};
};

/// The object's region next to a hand.
struct ObjectSegmentParams {
  double search_radius_m = 0.25;  ///< Region of interest: this far from the palm centre (3D); (0.05, 2].
  double grow_step_m = 0.04;      ///< Depth continuity: a 4-neighbour joins when its depth step is
                                  ///< below this; (0, 0.2].
  /// When the arm removal (below) took more than half of the grown region, the region is grown
  /// again from the same seeds with this stricter step, its arms removed likewise, and the larger of
  /// the two results kept: an object pressed against the body, or lying along the forearm, is one component
  /// with it at grow_step_m and would be removed with it. 0 = off; else (0, grow_step_m).
  double strict_grow_step_m = 0.02;
  double touch_step_m = 0.05;     ///< A seed (a pixel next to the hand) is this close in depth to its
                                  ///< hand neighbour; (0, 0.5].
  int touch_gap_px = 4;           ///< Seeds may be this far from the hand (edge holes of ToF sensors
                                  ///< separate the object from the fist); 1..10.
  double max_behind_palm_m = 0.2;   ///< Pixels farther than the palm's depth + this are background
                                    ///< (the body, the wall); > 0.
  double max_before_palm_m = 0.15;  ///< And nearer than palm depth - this are not the object; > 0.
  /// The forearm: a component of the grown region outside a ball of arm_inner_m around the palm
  /// that reaches beyond arm_exit_fraction of the search radius (or arm_exit_behind_m behind the
  /// palm) is an arm and is removed, with the corridor of this half width inside the ball leading
  /// from the palm centre to it; 0 = no arm removal; <= 0.5.
  double forearm_half_width_m = 0.045;
  double arm_inner_m = 0.1;         ///< (0, search_radius_m).
  double arm_exit_fraction = 0.8;   ///< (0, 1].
  double arm_exit_behind_m = 0.15;  ///< > 0.
  int arm_min_px = 8;               ///< Fewer exit pixels: no arm; >= 1.
  int skin_dilate_px = 1;           ///< With a skin mask: hand-mask pixels within this of skin stay
                                    ///< the hand's (registration slack); 0..15.
  /// Parts the region's depth continuity cannot reach: a mug's handle turned away from the camera
  /// lies behind the body's silhouette edge, separated from it by the sensor's edge holes. A
  /// component of candidates within attach_gap_px of the grown region, at most attach_max_fraction
  /// of its area, whose median depth is within attach_behind_m behind the region's deepest pixel
  /// (and not in front of its nearest), joins it; 0 px = off (the default: on the synthetic held
  /// objects it joined more wrong parts than handles, docs/objects.md); 0..10.
  int attach_gap_px = 0;
  double attach_behind_m = 0.08;     ///< (0, 0.5].
  double attach_max_fraction = 0.35; ///< (0, 1].
  int open_px = 0;                  ///< Morphological opening radius of the region (fringes); 0..5.
  double min_area_m2 = 0.002;       ///< Smaller regions are no object; > 0.
  double max_area_m2 = 0.12;        ///< Larger regions are no object (the body); > min_area_m2.
  int min_area_px = 30;             ///< And at least this many pixels; >= 1.
  bool remove_planes = true;        ///< Remove a supporting plane (table top) from the region.
  double plane_inlier_m = 0.015;    ///< Plane pixels are within this of the fitted plane; > 0.
  double plane_max_tilt_deg = 35;   ///< A supporting plane's normal is within this of the camera's
                                    ///< vertical (y) axis; 0..90.
  double plane_min_area_m2 = 0.01;  ///< And its inliers cover at least this; > 0.
  int plane_iterations = 60;        ///< RANSAC hypotheses; 1..1000.
  /// Before classification: the visible surface's median is pushed back along its viewing ray by
  /// this fraction of half the visible width (most held objects are round: 0.87 for a cylinder);
  /// 0..2.
  double center_push_fraction = 0.8;
  std::vector<std::string> Validate() const;
};

/// Features of an object region (HOG over the thesis's cues, plus its metric size).
struct ObjectFeatureParams {
  int window_px = 40;         ///< The region's square crop is resized to this; 16..256, a multiple
                              ///< of cell_px (held objects are 15..60 px wide at 1..3 m).
  int cell_px = 8;            ///< HOG cell; block = 2x2 cells, stride = 1 cell.
  int bins = 9;               ///< HOG orientation bins; 2..36.
  bool mask_channel = true;   ///< HOG of the binary mask (the silhouette).
  bool depth_channel = true;  ///< HOG of the relative depth inside the mask (surface shape).
  bool normal_channel = true; ///< HOG of the surface-normal z component from depth.
  bool edge_channel = false;  ///< HOG of Canny edges of the colour (needs color_at_depth).
  /// HOG of the colour frame's grey level around the region: the same crop (centre, rotation,
  /// mirror) mapped into the colour image through the calibration at the region's depth, widened by
  /// color_context so that parts without depth (a handle) are inside it. Without ctx.color the
  /// channel is blank (zeros), so a depth-only frame still gets a prediction from the other cues.
  bool color_channel = true;
  double color_context = 1.25;  ///< The colour crop's side over the region crop's; [1, 3].
  int color_window_px = 0;  ///< The colour crop's window; 0 = window_px; else like window_px.
  /// HOG of the colour crop's likeness to the object's own colour (the median colour under the
  /// region's mask, by chromaticity and brightness), plus two values: the share of object-coloured
  /// crop pixels outside the region on the side away from the hand and on the hand's side. A
  /// handle without depth is object-coloured wherever the background's contrast in grey is low.
  /// Needs color_channel's window (blank without ctx.color).
  bool color_match_channel = true;
  bool metric = true;         ///< Width, height, depth extent, area in metres (scale cues).
  bool mirror = true;         ///< Mirror the crop so that the holding hand is on its left.
  bool shape = true;          ///< Silhouette and surface shape: solidity, holes, the deepest
                              ///< concavity, plane-fit residual, curvature along both axes.
  bool rotate = true;         ///< Rotate the crop by at most 45 degrees so the region's principal
                              ///< axis is vertical or horizontal (undoes the hand's roll).
  double min_elongation = 1.15;  ///< ... when its axis ratio (sqrt of the eigenvalue ratio) is at
                                 ///< least this (rounder regions have no stable axis); >= 1.
  double depth_range_m = 0.1;    ///< Relative depth channel: +-this maps to the 8-bit range; > 0.
  /// Number of features for these params.
  int Length() const;
  /// How many of them are the metric and shape values at the end (the rest is HOG).
  int ScalarCount() const;
  std::vector<std::string> Validate() const;
};

/// Every field of the object parameters with its name, once: f(name, field) for each, in order. The
/// pipeline configuration (objects.segment.*) and the model files read and write through these, so a
/// field cannot be written but not read, or appear in one and not the other. P is the params struct,
/// const or not.
template <class P, class F>
  requires std::is_same_v<std::remove_const_t<P>, ObjectSegmentParams>
void ForEachField(P& p, F&& f) {
  f("search_radius_m", p.search_radius_m);
  f("grow_step_m", p.grow_step_m);
  f("strict_grow_step_m", p.strict_grow_step_m);
  f("touch_step_m", p.touch_step_m);
  f("touch_gap_px", p.touch_gap_px);
  f("max_behind_palm_m", p.max_behind_palm_m);
  f("max_before_palm_m", p.max_before_palm_m);
  f("forearm_half_width_m", p.forearm_half_width_m);
  f("arm_inner_m", p.arm_inner_m);
  f("arm_exit_fraction", p.arm_exit_fraction);
  f("arm_exit_behind_m", p.arm_exit_behind_m);
  f("arm_min_px", p.arm_min_px);
  f("skin_dilate_px", p.skin_dilate_px);
  f("attach_gap_px", p.attach_gap_px);
  f("attach_behind_m", p.attach_behind_m);
  f("attach_max_fraction", p.attach_max_fraction);
  f("open_px", p.open_px);
  f("min_area_m2", p.min_area_m2);
  f("max_area_m2", p.max_area_m2);
  f("min_area_px", p.min_area_px);
  f("remove_planes", p.remove_planes);
  f("plane_inlier_m", p.plane_inlier_m);
  f("plane_max_tilt_deg", p.plane_max_tilt_deg);
  f("plane_min_area_m2", p.plane_min_area_m2);
  f("plane_iterations", p.plane_iterations);
  f("center_push_fraction", p.center_push_fraction);
}
template <class P, class F>
  requires std::is_same_v<std::remove_const_t<P>, ObjectFeatureParams>
void ForEachField(P& p, F&& f) {
  f("window_px", p.window_px);
  f("cell_px", p.cell_px);
  f("bins", p.bins);
  f("mask_channel", p.mask_channel);
  f("depth_channel", p.depth_channel);
  f("normal_channel", p.normal_channel);
  f("edge_channel", p.edge_channel);
  f("color_channel", p.color_channel);
  f("color_context", p.color_context);
  f("color_window_px", p.color_window_px);
  f("color_match_channel", p.color_match_channel);
  f("metric", p.metric);
  f("shape", p.shape);
  f("mirror", p.mirror);
  f("rotate", p.rotate);
  f("min_elongation", p.min_elongation);
  f("depth_range_m", p.depth_range_m);
}

/// An object found next to a hand.
struct DetectedObject {
  int hand_id = 0;                    ///< HandObservation::id of the hand holding it.
  /// The holding hand's palm centre (depth pixels); NaN when unknown (ObjectFromMask). The features
  /// mirror the crop so that the hand is always on the same side (a mug's handle points away from it).
  cv::Point2d hand_px{kNaN, kNaN};
  cv::Rect bbox_px;                   ///< Of `mask`, depth image.
  cv::Mat mask;                       ///< CV_8UC1 of bbox_px's size, 255 = object.
  int area_px = 0;
  double area_m2 = kNaN;
  cv::Point2d center_px{0, 0};        ///< Projection of center_m.
  cv::Point3d surface_center_m{kNaN, kNaN, kNaN};  ///< Median of the visible surface points.
  /// The object's centre (not its visible surface): the surface centre pushed back along the
  /// viewing ray by the half depth the category and visible size suggest.
  cv::Point3d center_m{kNaN, kNaN, kNaN};
  double distance_m = kNaN;           ///< |center_m|, metres from the depth camera.
  cv::Vec3d extent_m{kNaN, kNaN, kNaN};  ///< Width, height (along the region's principal axes in
                                         ///< the image) and depth extent of the visible surface.
  std::string category;               ///< A label of the model; empty = not classified.
  double confidence = 0;              ///< 0..1.
};

/// The object region touching a hand: pixels grown from the hand's border through depth
/// continuity, within search_radius_m of the palm, not beyond the wrist line (the forearm), minus
/// the hand's own pixels (and skin pixels when ctx has a skin mask), minus supporting planes; the
/// largest such component touching the hand. nullopt when there is none of object size.
/// \throws InvalidArgument on a wrong depth type or size, depth_unit_m <= 0, invalid params.
std::optional<DetectedObject> SegmentHeldObject(const ObjectContext& ctx,
                                                const HandObservation& hand,
                                                const ObjectSegmentParams& params = {});

/// An object region given as a mask (real training samples, ground truth): measured as
/// SegmentHeldObject measures its region. \param mask CV_8UC1 at depth size, non-zero = object.
/// \return nullopt when the mask is empty or has fewer than 3 valid depths.
/// \throws InvalidArgument as SegmentHeldObject, or on a wrong mask type or size.
std::optional<DetectedObject> ObjectFromMask(const ObjectContext& ctx, const cv::Mat& mask, int hand_id,
                                             const ObjectSegmentParams& params = {});

/// The feature vector of an object region (its length depends only on params).
/// \throws InvalidArgument on invalid params or an empty object.
std::vector<float> ObjectFeatures(const ObjectContext& ctx, const DetectedObject& object,
                                  const ObjectFeatureParams& params = {});

struct ObjectTrainParams {
  double svm_c = 0.1;    ///< Linear SVM C; <= 0 = chosen by cv::ml::SVM::trainAuto (k-fold).
  int auto_folds = 5;    ///< Folds for trainAuto; 2..20.
  /// The metric and shape values (ObjectFeatureParams::ScalarCount, the last ones) count this many
  /// times a standardised HOG value: their stored scale is the standard deviation divided by it.
  /// A dozen numbers among 1700 HOG values barely move a linear SVM regularised as one otherwise.
  /// 1 = plain standardisation; [1, 100].
  double scalar_weight = 3;
  std::vector<std::string> Validate() const;
};

/// A trained object classifier: standardisation + one linear SVM per label (one vs rest, trained
/// with cv::ml::SVM, LINEAR kernel), stored as explicit weights: score_k = w_k . z + b_k with
/// z = (x - mean) / scale; the label is the best score.
struct ObjectModel {
  std::vector<std::string> labels;       ///< Class index -> label.
  ObjectFeatureParams features;
  ObjectSegmentParams segment;           ///< The segmentation the model was trained behind.
  std::vector<float> feature_mean;       ///< Standardisation: (x - mean) / scale.
  std::vector<float> feature_scale;      ///< > 0.
  cv::Mat svm_weights;                   ///< CV_32F, labels.size() x dims.
  cv::Mat svm_bias;                      ///< CV_32F, labels.size() x 1.
  int training_samples = 0;
  double training_accuracy = kNaN;       ///< On the training set, 0..1.
  std::vector<std::string> Validate() const;
};

/// The object's half depth along the viewing ray behind its visible surface's median, by category:
/// round objects (cup, mug, bottle, bowl) 0.87 of half the visible width (a cylinder's visible
/// median), box half the visible width, book 1.5 cm (half its thickness); unknown categories
/// `fallback_fraction` of half the visible width.
double ObjectCenterPushM(const std::string& category, double visible_width_m,
                         double fallback_fraction);

/// Trains from features and labels (same length, >= 2 distinct labels). Deterministic.
/// \throws InvalidArgument on empty or inconsistent input.
ObjectModel TrainObjectClassifier(const std::vector<std::vector<float>>& features,
                                  const std::vector<std::string>& labels,
                                  const ObjectFeatureParams& feature_params,
                                  const ObjectSegmentParams& segment_params,
                                  const ObjectTrainParams& train_params = {});

struct ObjectPrediction {
  std::string label;
  double confidence = 0;             ///< 0..1 (softmax of the SVM decision values).
  std::vector<double> scores;        ///< Per label, same order as ObjectModel::labels.
};

class ObjectClassifier {
 public:
  /// \throws InvalidArgument on an invalid model.
  explicit ObjectClassifier(ObjectModel model);
  ObjectPrediction Predict(const std::vector<float>& features) const;
  /// Features + Predict; sets object.category and object.confidence, then refines center_m and
  /// distance_m with the category's depth model.
  void Classify(const ObjectContext& ctx, DetectedObject& object) const;
  const ObjectModel& model() const;

 private:
  ObjectModel model_;
};

}  // namespace rgbdhand
