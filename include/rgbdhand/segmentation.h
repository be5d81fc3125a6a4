#pragma once

/// \file segmentation.h
/// People and hands from an RGB-D frame (issue 5): people as depth layers (depth-histogram peaks and
/// region growing), hand candidates (nearest point, nearest skin point in 3D), hand regions by one
/// of five methods, optionally fused with a skin mask, then described (hand_shape.h).
/// docs/segmentation.md gives each method's pros and cons.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/frame.h"
#include "rgbdhand/hand.h"
#include "rgbdhand/hand_shape.h"

namespace rgbdhand {

enum class SegmentMethod {
  kBand,        ///< Depth band around the hand's depth, within half a body length (contour paper, Alg. 1).
  kRect,        ///< Rectangle around the palm, depth within T of the palm's (fusion paper, formula 10).
  kSphere,      ///< Points within a radius of the nearest point, in 3D.
  kGrow,        ///< Seed growing from the nearest point while depth steps are small.
  kSphereGrow,  ///< Growing confined to the sphere.
};
std::string ToString(SegmentMethod method);  ///< band, rect, sphere, grow, sphere-grow
std::optional<SegmentMethod> SegmentMethodFromString(std::string_view name);
std::vector<std::string> SegmentMethodNames();

/// One person: a grown depth layer of person size.
struct Person {
  int id = 0;             ///< 1..n in this frame.
  cv::Rect bbox_px;       ///< Of `mask` in the depth image.
  cv::Mat mask;           ///< CV_8UC1 of bbox_px's size, 255 = this person.
  double depth_m = kNaN;  ///< Median depth (metres; NaN for relative depth).
  double depth_units = 0; ///< Median depth in the frame's units.
  int area_px = 0;
  bool full_size = true;  ///< false: no person-sized layer was found and this is the nearest layer
                          ///< standing in for one (a hand crop, a hand before an empty room).
};

/// Floor (and ceiling) removal before the people are grown: RANSAC plane fits on a grid of 3D
/// points, planes whose normal is near the camera's vertical axis. Metric depth only.
struct PlaneRemovalParams {
  bool enabled = true;               ///< Remove near-horizontal planes (floor, ceiling, table tops).
  int max_planes = 2;                ///< Planes removed at most; 0..5.
  double max_tilt_deg = 35;          ///< Normal within this of the image's vertical axis; 0..90.
  double inlier_m = 0.03;            ///< Point-to-plane distance of an inlier, metres; (0, 0.5].
  double min_inlier_fraction = 0.04; ///< A plane needs this fraction of the sampled points; (0, 1).
  int iterations = 150;              ///< RANSAC hypotheses per plane; 1..10000.
  int sample_step_px = 4;            ///< Grid step of the sampled points, pixels; 1..32.
  std::vector<std::string> Validate() const;
};

/// People as grown depth layers (the surveillance thesis): histogram of valid depths, smoothed,
/// peaks where a bin exceeds both neighbours, a region grown from each peak's densest point.
/// Sizes in metres apply to metric depth; the `_units`/`_fraction` fields to relative depth.
struct PersonParams {
  double min_depth_m = 0.2;        ///< Valid depth range, metres; >= 0.
  double max_depth_m = 8.0;        ///< > min_depth_m.
  double bin_width_m = 0.10;       ///< Histogram bin, metres; (0, 2].
  double bin_width_units = 6;      ///< Relative depth: bin in depth units; >= 1.
  int smooth_radius_bins = 1;      ///< Box smoothing of the histogram, bins either side; 0..10.
  int min_peak_px = 150;           ///< A peak needs this many pixels in its bin; >= 1.
  int max_peaks = 12;              ///< Peaks grown at most (largest first); 1..64.
  int density_cell_px = 8;         ///< Densest point: cell of the layer's density map, pixels; 1..64.
  double grow_step_m = 0.03;       ///< Region growing: largest depth step between 4-neighbours, metres; > 0.
  double grow_step_units = 4;      ///< Relative depth: the same in depth units; > 0.
  double min_area_m2 = 0.15;       ///< A person covers at least this (metric); > 0.
  double min_height_m = 0.45;      ///< Bounding-box height at least this, metres; > 0.
  double max_width_m = 1.8;        ///< Wider layers (walls) are not people, metres; > min.
  double max_height_m = 2.4;       ///< Taller layers (side walls) are not people, metres.
  double max_depth_extent_m = 0.8; ///< 5th..95th percentile depth spread at most, metres; > 0.
  double max_extent_per_width = 1.0;  ///< And at most this times the layer's width: a strip of a side
                                   ///< wall or a corner recedes in depth faster than it is wide, a
                                   ///< person (arms are few of its pixels) does not; > 0.
  double min_plane_rms_m = 0.013;   ///< Flatter layers (walls, doors) are not people: RMS distance from
                                   ///< their best plane below this, metres; 0 = no test.
  double min_area_fraction = 0.03; ///< Relative depth: a person covers this fraction of the image; (0, 1].
  double max_area_fraction = 0.85; ///< Relative depth: at most this fraction; (min, 1].
  double attach_margin_m = 0.3;     ///< Smaller layers nearer than a person and within this of its box
                                   ///< join it (an arm cut off by a depth jump), metres; >= 0.
  double attach_margin_fraction = 0.05;  ///< Relative depth: the margin as a fraction of the image height.
  double merge_step_m = 0.12;      ///< Layers whose median depths differ by at most this, stacked in the
                                   ///< image (horizontal overlap >= half the narrower one) within
                                   ///< merge_gap_m, are one person cut by a nearer layer (a forearm
                                   ///< across the neck or chest) and are joined, metres; 0 = off; >= 0.
  double merge_gap_m = 0.15;       ///< Largest vertical gap between such layers, metres at their depth; >= 0.
  double merge_step_units = 0;     ///< Relative depth: the same in depth units; 0 = off (default); >= 0.
  int min_part_px = 40;            ///< Smaller grown layers are noise; >= 1.
  int max_people = 6;              ///< People kept at most (largest first); 1..32 (six: the thesis).
  std::vector<std::string> Validate() const;
};

/// Hand candidates: the nearest point of each person (or the nearest skin point).
struct CandidateParams {
  int max_hands_per_person = 2;      ///< 1 or 2.
  int max_hands_per_person_relative = 1;  ///< Relative depth: 1 or 2 (no metric cue tells a second hand
                                          ///< from a forearm there, so one by default).
  int robust_window_px = 5;          ///< Median window applied before the nearest point is taken; 1, 3 or 5.
  double min_protrusion_m = 0.12;    ///< A hand of a person-sized layer is this much nearer than the
                                     ///< layer's median depth, metres; >= 0.
  double min_protrusion_units = 8;   ///< Relative depth: the same in depth units; >= 0.
  double second_protrusion_m = 0.06; ///< The second hand of a person: this much in front, metres; >= 0.
  int max_attempts = 3;              ///< Candidates tried per person for its first hand (the next nearest
                                     ///< point after a region that is not hand-like); 1..10.
  double arm_exclusion_m = 0.5;      ///< The second hand is not on the first one's arm: the arm grown from
                                     ///< the first hand over smooth depth within this radius, metres, out
                                     ///< to the elbow (fingertip to elbow is about 0.45 m); > 0.
  double second_shadow_m = 0.03;     ///< Metric: no second hand when its candidate has a pixel of the first
                                     ///< hand's front part (hand and forearm) within this radius and this
                                     ///< much nearer: it is the forearm's rim or the arm behind it, not a
                                     ///< hand; 0 = off; 0..1.
  double arm_end_gap_m = 0.12;       ///< Metric: a candidate (either hand) moves to the end of its arm when that
                                     ///< end is this much farther from the body's centre; > 0.
  double max_below_top_m = 0.8;      ///< Metric: a hand is at most this far below the top of its person
                                     ///< (raised hands; the hanging hand is not reported); > 0.
  double separation_m = 0.22;        ///< The second hand is outside this sphere around the first, metres; > 0.
  double separation_fraction = 0.25; ///< Relative depth: outside this fraction of the image height; (0, 1].
  int min_hand_px = 40;              ///< The region found around a candidate needs this many pixels; >= 1.
  double min_hand_area_m2 = 0.002;   ///< Metric: and this area; >= 0.
  int min_skin_px = 15;              ///< Skin candidates: skin pixels of a person needed; >= 1.
  double max_palm_radius_m = 0.06;   ///< Hand-like: the palm radius at most this, metres; > 0.
  double max_palm_radius_fraction = 0.2;  ///< Relative depth: as a fraction of the image height; (0, 1].
  double max_hand_area_m2 = 0.08;    ///< Hand-like: the (wrist-cut) area at most this, m^2; > 0.
  int max_exit_sectors = 6;          ///< Hand-like: the rough region leaves its ROI (border or sphere shell)
                                     ///< in at most this many of 16 directions (a forearm: 1..3); 0..16.
                                     ///< Only exit pixels with 2 or more region neighbours at a similar
                                     ///< depth count (flying pixels are no surface).
  std::vector<std::string> Validate() const;
};

/// `band`: [d0 - offset, d0 + offset] within half a body length of the hand (contour paper, Alg. 1).
struct BandParams {
  double offset_m = 0.12;            ///< Band half width, metres; > 0.
  double offset_units = 14;          ///< Relative depth: in depth units; > 0.
  double half_body_m = 0.25;         ///< Radius in the image, as metres at the hand's depth; > 0.
  double half_body_fraction = 0.35;  ///< Relative depth: radius as a fraction of the image height; (0, 1].
  std::vector<std::string> Validate() const;
};

/// `rect`: a rectangle centred on the palm, depth within T of the palm's (fusion paper, formula 10;
/// its T = 1000 Kinect units is far too wide for a hand before a body and is not the default).
struct RectParams {
  double half_size_m = 0.16;         ///< Half side of the rectangle at the hand's depth, metres; > 0.
  double half_size_fraction = 0.3;   ///< Relative depth: as a fraction of the image height; (0, 1].
  double threshold_m = 0.12;         ///< T, metres; > 0.
  double threshold_units = 14;       ///< Relative depth: T in depth units; > 0.
  std::vector<std::string> Validate() const;
};

/// `sphere`: points within a radius of the nearest point in 3D. For relative depth an ellipsoid:
/// radius_fraction of the image height in the image, radius_units in depth.
struct SphereParams {
  double radius_m = 0.14;          ///< Metres; (0, 1].
  double radius_fraction = 0.3;    ///< Relative depth: image radius as a fraction of the height; (0, 1].
  double radius_units = 20;        ///< Relative depth: depth radius in units; > 0.
  /// Metric depth: the sphere holds the palm. When the hand cut out of the sphere has its palm disc,
  /// out to the fixed wrist cut (HandShapeParams::wrist_cut_palm_radii from the palm centre), reaching
  /// beyond the sphere (a candidate at the fingertips of a hand held up: the sphere ends in the
  /// palm), the sphere moves from the candidate towards the palm centre by that shortfall and the
  /// hand is cut out again. docs/segmentation.md.
  bool hold_palm = true;
  /// hold_palm: the smallest shortfall that moves the sphere, metres; [0, 1]. Below 1 cm the new mask
  /// differs by a pixel or so, and every move costs a second cut (scene 0 of the pipeline benchmark:
  /// +8 % instructions with 0, +2.5 % with 0.01, for the same masks within 0.004 mean IoU).
  double hold_palm_min_m = 0.01;
  std::vector<std::string> Validate() const;
};

/// `grow` (and `sphere-grow`, confined to the sphere): seed growing from the nearest point.
struct GrowParams {
  double step_m = 0.025;           ///< Largest depth step between 4-neighbours, metres; > 0.
  double step_units = 3;           ///< Relative depth: in depth units; > 0.
  double max_radius_m = 0.20;      ///< grow: the growing is confined to this radius (its ROI), metres; > 0.
  double max_radius_fraction = 0.4;///< Relative depth: as a fraction of the image height; (0, 1].
  std::vector<std::string> Validate() const;
};

/// Skin fusion: the region is intersected with the (dilated) skin mask mapped into the depth frame.
struct FuseParams {
  int skin_dilate_px = 3;            ///< Dilation of the mapped skin mask (registration slack); 0..31.
  double min_kept_fraction = 0.2;    ///< Fall back to the depth region when skin keeps less than this; 0..1.
  std::vector<std::string> Validate() const;
};

/// Colour at the silhouette's rim (SegmentationParams::color_rim): the sensor loses or mixes the
/// depth of the pixels on both sides of a hand's outline, and the rim rule can only guess which
/// side a lost pixel lies on. The colour camera sees those pixels. Each depth hole or mixed reading
/// within one pixel of the silhouette is looked up in the colour image where the hand's surface
/// there would project, and goes to the hand or the background by whichever it is nearer in
/// colour: the nearest colour among the hand's kept pixels or among the background pixels (two or
/// more pixels out) within `window_px`. Needs colour, metric depth and a person-sized layer (not a
/// dataset's hand crop, whose colour is only assumed registered); otherwise nothing changes.
struct ColorRimParams {
  bool enabled = true;
  int window_px = 3;          ///< Chessboard radius of the neighbourhood searched for hand and background colours; 1..10.
  double min_margin = 12;     ///< One side must be nearer by this much (8-bit BGR, Euclidean); 0..255.
  /// ... and by this fraction of the two distances' sum: a colour mixed about half and half (a
  /// colour pixel across the outline) decides nothing; 0..1.
  double min_relative_margin = 0.5;
  /// Pixels beyond the wrist line, or less than this far on the hand's side of it, stay as the rim
  /// rule left them (the forearm has the hand's colour); 0..20.
  double wrist_guard_px = 2;
  /// Only where the colour camera is about as fine as the depth camera or finer: colour focal length
  /// over depth focal length (colour pixels per depth pixel at one distance) at least this. A Kinect v2
  /// at 1920x1080 has 2.96, at 960x540 1.48; at 480x270 (0.74) the colour pixel is larger than the
  /// depth pixel and the rule made the silhouettes worse (docs/segmentation.md); 0..100.
  double min_color_px_per_depth_px = 0.9;
  std::vector<std::string> Validate() const;
};

struct SegmentationParams {
  SegmentMethod method = SegmentMethod::kSphere;  ///< The method; sphere did best (docs/segmentation.md).
  bool find_people = true;         ///< false: the whole valid frame is one person.
  PlaneRemovalParams planes;
  PersonParams people;
  CandidateParams candidates;
  BandParams band;
  RectParams rect;
  SphereParams sphere;
  GrowParams grow;
  FuseParams fuse;
  /// De-noising, palm centre and wrist cut (hand_shape.h). A frame's hands are far and small, their
  /// fingers merge, and their masks end where the region ends, so the wrist is cut where the mask
  /// narrows and the palm centre placed from the wrist (mean IoU +0.01..0.03, median palm error
  /// -1..-7 mm on the synthetic sets), then moved to the wrist's crease in depth, or, for a stub of
  /// forearm behind a raised hand, to where the depth steps back (mean IoU +0.013..0.017; not for a
  /// dataset's hand crop); dataset crops through DescribeHand keep HandShapeParams' own defaults.
  HandShapeParams shape{.palm_center_from_wrist_palm_radii = 1.1, .wrist_narrowing_fraction = 0.7, .wrist_crease_m = 0.003,
                        .wrist_step_m = 0.008};
  int fill_edge_holes_px = 1;      ///< Depth holes within this distance of a region join it (silhouette losses); 0..5.
  /// How the edge holes are reached: 8 = square neighbourhood (chessboard distance), 4 = diamond
  /// (city-block). 4 leaves out the background's rim that 8 takes in at the corners, so masks are
  /// not a pixel too wide all round (mean IoU +0.03..0.05 on the synthetic sets), but a far
  /// finger, two or three pixels wide and mostly holes, falls apart, and pointing loses its finger
  /// (docs/segmentation.md); so 8 is the default. 4 or 8.
  int edge_holes_connectivity = 8;
  /// The reported palm centre (palm_center_px, palm_center_m) of a small palm is measured again, on
  /// the region with its edge holes joined through these neighbours (the palm mask, described
  /// without its contour); the mask, contour, inscribed circle, palm radius, fingers and pointing
  /// are the edge_holes_connectivity mask's, and so are the sphere's rules, which run before the
  /// centre is replaced. 4 leaves out the ring of background holes that 8 take in: that ring makes
  /// a far palm a pixel too wide all round, which moves its wrist cut and its centre; a far
  /// finger's holes do not matter to the palm centre. Median palm error 12.6 / 16.6 / 13.0 / 12.0 mm
  /// -> 10.3 / 14.4 / 10.6 / 11.3 mm on the four synthetic sets (docs/segmentation.md). 4 or 8;
  /// equal to edge_holes_connectivity (or tight_edges on) = the mask's centre.
  int palm_holes_connectivity = 4;
  /// The palm mask is used for hands whose palm radius (the mask's) is below this, in pixels: the
  /// ring is a pixel wide, which matters on a small palm (median palm error 13.9 -> 11.5 mm for
  /// radii under 8 px on the synthetic sets, 9.5 -> 8.5 mm for 8 to 11 px, 6.7 -> 6.3 mm for 11 to
  /// 15 px), and the second description costs most on a near, large hand (docs/segmentation.md). 1..1000.
  double palm_holes_max_radius_px = 8;
  /// Tight silhouettes (off by default): instead of every hole next to the region, a hole or a
  /// mixed ("flying") reading behind the region joins only where at least two of its eight
  /// neighbours are region pixels, so the hand's own rim joins and the background's rim stays out,
  /// and the hand's flying rim pixels join the mask (their readings are kept as measured).
  /// Mean IoU 0.83..0.87 against 0.75..0.79 on the synthetic sets, but a far finger (2-3 px wide,
  /// mostly lost) falls apart and pointing from 2-3 m gets worse (docs/segmentation.md): use it
  /// where the masks are the product. Replaces edge_holes_connectivity when on.
  bool tight_edges = false;
  /// Each hand's HandObservation::silhouette by the rim rule (on by default): the hand's mask less
  /// every depth hole the rule leaves out (the every-hole rule's ring and what the closing swept
  /// in), plus the flying pixels it takes in next to the mask. A hole or flying pixel joins when it
  /// shares an edge with a region pixel and 2 x edge + corner neighbours in the region >= 3. The
  /// mask, contour, fingers and pointing do not change; label images, overlays and `eval segment`
  /// get the tighter pixels (sphere mean IoU 0.85..0.89 against 0.75..0.79 for the mask on the
  /// synthetic sets, docs/segmentation.md). Nothing to do when tight_edges is on (the mask is tight already).
  bool tight_silhouette = true;
  /// The silhouette's rim decided by colour where the depth was lost (ColorRimParams; frames with
  /// colour and metric depth, the silhouette only: the mask, contour, fingers and pointing stay).
  ColorRimParams color_rim;
  std::vector<std::string> Validate() const;
};

/// One hand candidate (before the region is cut out).
struct HandCandidate {
  int person_id = 0;
  cv::Point px{0, 0};              ///< Depth-image pixel.
  double depth_units = 0;          ///< Robust depth there, depth units.
  cv::Point3d point_m{kNaN, kNaN, kNaN};  ///< Metric only.
  bool from_skin = false;          ///< Chosen as the nearest skin point.
  bool full_size_person = true;    ///< Its person is a person-sized layer (Person::full_size).
};

struct SegmentationTimings {
  double people_ms = 0;    ///< First pass: planes, histogram, growing.
  double hands_ms = 0;     ///< Candidates, regions, description (ROIs only).
};

struct SegmentationResult {
  std::vector<Person> people;
  std::vector<HandObservation> hands;  ///< Ids 1..n; person_id set.
  std::vector<HandCandidate> candidates;  ///< The candidates that became hands, same order.
  cv::Mat person_labels;   ///< CV_8UC1 at depth size: person id, 0 = none.
  SegmentationTimings timings;
};

/// People of a depth frame. \param depth CV_16UC1 at calibration.depth's size (0 = invalid).
/// `depth_unit_m` <= 0 means relative depth.
/// \return people, largest first, ids 1..n; empty when there is no valid depth.
/// \throws InvalidArgument on a wrong type, a size mismatch or invalid params.
std::vector<Person> SegmentPeople(const cv::Mat& depth, double depth_unit_m, const CameraIntrinsics& k,
                                  const SegmentationParams& params = {});

/// The skin mask of the colour frame (CV_8UC1, non-zero = skin) brought into the depth frame through
/// the calibration (each valid depth pixel's 3D point projected into the colour camera). With
/// relative depth the colour is assumed registered and only scaled.
/// \return CV_8UC1 0/255 of `roi`'s size (the whole depth frame when roi is empty).
cv::Mat SkinMaskAtDepth(const cv::Mat& depth, double depth_unit_m, const RgbdCalibration& calibration,
                        const cv::Mat& skin_mask_color, cv::Rect roi = {});

/// A hand's mask (in the depth frame) mapped into the colour frame: CV_8UC1 0/255 at colour size.
cv::Mat HandMaskToColor(const HandObservation& hand, const cv::Mat& depth, double depth_unit_m,
                        const RgbdCalibration& calibration);

/// The segmenter: people, candidates, one method's region per candidate, DescribeHand.
/// Immutable after construction; Segment() is const and thread-safe.
class HandSegmenter {
 public:
  /// \throws InvalidArgument when params.Validate() reports problems.
  explicit HandSegmenter(const SegmentationParams& params = {});
  /// \param frame  depth CV_16UC1 (0 = invalid) at frame.calibration.depth's size;
  ///               frame.depth_unit_m <= 0 = relative depth (thresholds in units, metric fields NaN).
  /// \param skin_mask_color  CV_8UC1 at the colour size (non-zero = skin); empty = no skin: candidates
  ///               from depth only and no fusion. Given: candidates are the nearest skin points and the
  ///               regions are intersected with skin.
  /// \return people and hands; empty (not an error) when there is no hand or no valid depth.
  /// \throws InvalidArgument on a wrong type or a size mismatch with the calibration.
  SegmentationResult Segment(const RgbdFrame& frame, const cv::Mat& skin_mask_color = {}) const;
  const SegmentationParams& params() const { return params_; }

 private:
  SegmentationParams params_;
};

}  // namespace rgbdhand
