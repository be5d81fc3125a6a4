#pragma once

/// \file synth_objects.h
/// Synthetic objects of the six categories of object_category.h (issue 9): cups, boxes, mugs,
/// books, bottles and bowls built from the analytic primitives of synth_geometry.h, held in a hand
/// or standing on a table. Sizes, colours and placement rules: docs/synth.md, "Objects".
///
///   SynthRng rng(7);
///   ObjectSpec spec = RandomObjectSpec(ObjectCategory::kMug, rng);  // size and colour
///   spec.id = 1;
///   spec.center_m = {0.1, 0.2, 1.5};                                  // caller places it
///   AddObject(scene, spec);                                           // labelled object_id = 1
///
/// Object frame: origin at the centre of the bounding box; local -y is the object's up (so an
/// upright object has rotation = identity, as the camera's y points down); a mug's handle points
/// along local +x; a book lies with its thickness along local y.

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/object_category.h"
#include "rgbdhand/synth_geometry.h"
#include "rgbdhand/synth_random.h"

namespace rgbdhand {

struct Scene;  // synth_render.h

/// One object: category, pose, size and colour.
struct ObjectSpec {
  int id = 1;  ///< 1..255, its value in the object masks.
  ObjectCategory category = ObjectCategory::kCup;
  cv::Vec3d center_m{0, 0, 1};  ///< Centre of the object's bounding box, camera frame, metres.
  /// Object-to-camera rotation (proper). Object local -y is the object's up (camera y points down).
  cv::Matx33d rotation = cv::Matx33d::eye();
  /// Full extents of the bounding box in the object frame (width x, height y, depth z), metres,
  /// handle included. A mug's handle adds to x: body diameter + handle reach = size_m[0].
  cv::Vec3d size_m{0.08, 0.1, 0.08};
  cv::Vec3f albedo_bgr{0.7f, 0.3f, 0.2f};  ///< Diffuse colour, 0..1 per channel.

  /// Every problem: id out of 1..255, a non-finite centre, sizes outside [5 mm, 1 m] or non-finite,
  /// an improper rotation, albedo outside [0, 1], an unknown category, and shapes the category
  /// cannot build (a mug whose width - depth leaves no room for its handle, a bottle not tall
  /// enough for its shoulder and neck). Any centre is allowed (scenes live in any camera frame).
  std::vector<std::string> Validate() const;
};

/// Size ranges of a category (full extents, metres), as RandomObjectSpec draws them: each of
/// size_m[i] lies in [min_size_m[i], max_size_m[i]].
struct ObjectSizeRange {
  cv::Vec3d min_size_m;
  cv::Vec3d max_size_m;
};
ObjectSizeRange ObjectSizeRangeOf(ObjectCategory category);

/// A random object of the category: size drawn uniformly from the category's ranges (docs/synth.md)
/// and a colour from a palette that avoids skin hues (blues, greens, purples, greys, white,
/// black, saturated yellow), with jitter; a jittered colour that turns skin-like (HSV hue <= 0.15
/// or >= 0.95 with saturation > 0.25) is drawn again. id = 1; centre and rotation are left for
/// the caller.
ObjectSpec RandomObjectSpec(ObjectCategory category, SynthRng& rng);

/// The object's primitives, labelled object_id = spec.id (hand and person ids 0), in the camera
/// frame. Only a mug's handle capsules reach beyond the body, on local +x.
/// \throws InvalidArgument when spec.Validate() finds problems.
std::vector<Primitive> ObjectPrimitives(const ObjectSpec& spec);

/// The nearest a point comes to the object: min over its primitives of SignedDistance (< 0 inside).
double ObjectSignedDistance(const ObjectSpec& spec, const cv::Vec3d& point_m);

/// Appends the object's primitives (ObjectPrimitives) to the scene and records a SceneObject with
/// `held_by_hand_id` (0 = standing, not held).
/// \throws InvalidArgument when spec.Validate() finds problems.
void AddObject(Scene& scene, const ObjectSpec& spec, int held_by_hand_id = 0);

}  // namespace rgbdhand
