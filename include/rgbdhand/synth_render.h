#pragma once

/// \file synth_render.h
/// The synthetic scene and its renderer: a z-buffer rasteriser that intersects each primitive
/// analytically with the pixel rays inside the primitive's projected bounding box, Lambertian
/// colour shading, label images (hand and person masks), and a switchable Kinect v2-like depth
/// noise model.
///
/// A Scene lives in one camera's frame. Render the depth view from the scene as built (depth camera
/// frame) and the colour view from TransformScene(scene, calibration.depth_to_color): one geometry,
/// two cameras, registered exactly as the calibration says.

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/camera.h"
#include "rgbdhand/hand_model.h"
#include "rgbdhand/synth_geometry.h"
#include "rgbdhand/synth_objects.h"

namespace rgbdhand {

/// One directional light plus ambient light.
struct Lighting {
  cv::Vec3d direction_to_light{0.3, -0.8,
                               -0.5};  ///< Towards the light (need not be unit), camera frame.
  double ambient = 0.35;               ///< Ambient fraction, 0..1; the rest is Lambertian.
  double brightness = 1.0;             ///< Overall gain, > 0.
  cv::Vec3f color_gain_bgr{1.0f, 1.0f, 1.0f};  ///< Light colour (see LightColorGain()).

  std::vector<std::string> Validate() const;
};

/// Approximate BGR gain of a light of the given colour temperature (2000..10000 K), normalised so
/// that green is 1. Warm light (2700 K) is reddish, 6500 K is neutral.
cv::Vec3f LightColorGain(double kelvin);

/// Skin albedo (BGR, 0..1) from very light (0) to very dark (1) skin, piecewise linear through five
/// reference tones.
cv::Vec3f SkinAlbedo(double tone);

/// A hand in a scene, with what ground truth needs.
struct SceneHand {
  int id = 1;         ///< 1..255, its value in the hand masks.
  int person_id = 0;  ///< 0 when the hand belongs to nobody (test scenes).
  HandSide side = HandSide::kRight;
  Gesture gesture = Gesture::kOpen;
  bool in_transition = false;  ///< Between two gestures; `gesture` is the one it is closer to.
  HandGeometry geometry;
};

/// An object in a scene (synth_objects.h), with what ground truth needs.
struct SceneObject {
  ObjectSpec spec;
  int hand_id = 0;  ///< The hand holding it; 0 = standing, not held.
};

struct Scene {
  std::vector<Primitive> primitives;
  std::vector<SceneHand> hands;
  std::vector<SceneObject>
      objects;  ///< Recorded by AddObject(); their primitives are in `primitives`.
  Lighting lighting;
  cv::Vec3f background_bgr{0, 0, 0};  ///< Colour where no primitive is hit (0..1).

  /// Appends the hand's parts (labelled with its id and person id, coloured `skin_bgr`) and records
  /// it.
  void AddHand(const SceneHand& hand, const cv::Vec3f& skin_bgr);
  std::vector<std::string> Validate() const;
};

/// The scene seen from another camera frame (P' = R P + T applied to everything, light, hands and
/// objects included).
Scene TransformScene(const Scene& scene, const Extrinsics& e);

/// What each pixel ray of a camera hits first.
struct RenderedView {
  cv::Mat z_m;  ///< CV_64FC1: z of the nearest hit along the optical axis, metres; 0 = nothing hit.
  cv::Mat primitive;  ///< CV_32SC1: index into Scene::primitives of that hit, -1 = nothing.
};

/// Casts the ray through each pixel centre (col, row) of `k` (pinhole, distortion ignored) and
/// keeps the nearest hit. Each primitive is intersected only within its projected bounding box.
/// \throws InvalidArgument when `k` or the scene is invalid.
RenderedView RasterizeScene(const Scene& scene, const CameraIntrinsics& k);

/// Lambertian shading of a view: albedo * light gain * brightness * (ambient + (1 - ambient) max(0,
/// n.l)). \return CV_8UC3 BGR at the view's size.
cv::Mat ShadeColor(const Scene& scene, const RenderedView& view, const CameraIntrinsics& k);

enum class LabelKind { kHand, kPerson, kObject };
/// CV_8UC1 label image: per pixel the hand id (person id, object id) of the primitive hit, 0
/// elsewhere.
cv::Mat LabelImage(const Scene& scene, const RenderedView& view, LabelKind kind);

/// Colour image and label images of one camera, rendered together.
struct ColorRender {
  cv::Mat color;        ///< CV_8UC3 BGR, as ShadeColor(scene, RasterizeScene(scene, k), k).
  cv::Mat hand_mask;    ///< CV_8UC1, as LabelImage(..., LabelKind::kHand).
  cv::Mat person_mask;  ///< CV_8UC1, as LabelImage(..., LabelKind::kPerson).
  cv::Mat object_mask;  ///< CV_8UC1, as LabelImage(..., LabelKind::kObject).
};

/// The same images as RasterizeScene + ShadeColor + LabelImage, rendered band by band so that no
/// full-size z-buffer is ever allocated (faster at colour resolutions; the geometry is not
/// returned).
ColorRender RenderColor(const Scene& scene, const CameraIntrinsics& k);

/// Depth sensor noise, with the Kinect v2 (time-of-flight) figures the defaults come from:
///  - axial noise sigma(z) = axial_sigma0_m + axial_sigma_z2 * z^2, fitted through 1.3 mm at 1 m
///  and
///    2.7 mm at 3 m, the frontal (theta = 0) values of the axial model of Fankhauser et al.,
///    "Kinect v2 for mobile robot navigation: evaluation and modeling" (ICAR 2015) as docs/synth.md
///    quotes it;
///  - grazing angles: beyond ~70 degrees incidence the same study sees noise and losses grow
///  steeply,
///    so readings are dropped with a probability rising linearly from grazing_start_deg to
///    grazing_end_deg;
///  - object edges: a ToF pixel straddling a depth jump mixes both returns; libfreenect2's
///  edge-aware
///    filter removes most such pixels (holes) and the rest are flying pixels between the two
///    surfaces;
///  - random dropouts (dark or specular surfaces, multipath), a fraction of a percent;
///  - operating range 0.5 to 4.5 m (Microsoft's Kinect v2 specification); outside it there is no
///  reading;
///  - quantisation to the depth unit (1 mm for Kinect v2).
struct DepthNoiseParams {
  bool enabled = true;  ///< false: exact depth, only quantised (and limited to 16 bits).
  double axial_sigma0_m =
      0.00112;  ///< Constant part of the axial standard deviation, metres; >= 0.
  double axial_sigma_z2 = 0.000175;  ///< Growth with z^2, metres per square metre; >= 0.
  double grazing_start_deg = 70;     ///< Incidence angle where losses start; 0..90.
  double grazing_end_deg = 82;  ///< Incidence angle where every reading is lost; >= start, <= 90.
  double edge_jump_m =
      0.04;  ///< A depth step to a 4-neighbour above this makes an edge pixel; > 0.
  double edge_hole_probability = 0.6;  ///< Edge pixel with no reading; 0..1.
  double edge_flying_probability =
      0.25;  ///< Edge pixel with a depth between the two surfaces; 0..1, sum with holes <= 1.
  double dropout_probability = 0.002;  ///< Any pixel with no reading; 0..1.
  double min_range_m = 0.5;            ///< Nearer readings are lost; >= 0.
  double max_range_m = 4.5;            ///< Farther readings are lost; > min_range_m.

  std::vector<std::string> Validate() const;
};

/// The Kinect v2 model above (the defaults).
DepthNoiseParams Kinect2Noise();
/// Exact depth.
DepthNoiseParams NoDepthNoise();

/// Depth image of a view: z quantised to `depth_unit_m` (rounded) with the noise model applied.
/// `seed` drives the noise alone, so the same arguments give the same image.
/// \return CV_16UC1; 0 = no reading. Depths that do not fit in 16 bits are 0.
cv::Mat MakeDepthImage(const Scene& scene, const RenderedView& view, const CameraIntrinsics& k,
                       double depth_unit_m, const DepthNoiseParams& noise, uint64_t seed);

}  // namespace rgbdhand
