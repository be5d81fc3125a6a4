#pragma once

/// \file synth_geometry.h
/// Analytic primitives of the synthetic scenes (issue 3): spheres, ellipsoids, capsules, boxes,
/// cylinders and planes, with exact ray intersection, surface normals and signed distances.
/// All coordinates are metres in one camera frame (x right, y down, z forward; see camera.h).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "rgbdhand/camera.h"

namespace rgbdhand {

enum class PrimitiveShape { kSphere, kEllipsoid, kCapsule, kBox, kCylinder, kPlane };
std::string ToString(PrimitiveShape shape);

/// One solid. Which fields matter depends on `shape`; build primitives with the factories.
struct Primitive {
  PrimitiveShape shape = PrimitiveShape::kSphere;
  cv::Vec3d center_m{
      0, 0, 0};  ///< Centre (sphere, ellipsoid, box, cylinder), end A (capsule), a point (plane).
  cv::Vec3d end_m{0, 0, 0};  ///< Capsule end B.
  cv::Matx33d rotation =
      cv::Matx33d::eye();      ///< Local-to-camera rotation (ellipsoid, box, cylinder).
  cv::Vec3d size_m{0, 0, 0};   ///< Ellipsoid semi-axes, box half extents (local x, y, z).
  double radius_m = 0;         ///< Sphere, capsule, cylinder radius.
  double half_height_m = 0;    ///< Cylinder half height along its local y axis.
  cv::Vec3d normal{0, 0, -1};  ///< Plane normal (unit).
  cv::Vec3f albedo_bgr{0.5f, 0.5f, 0.5f};  ///< Diffuse reflectance per channel, 0..1.
  int hand_id = 0;                         ///< > 0: part of that hand (its value in hand masks).
  int person_id = 0;  ///< > 0: part of that person (its value in person masks).
  int object_id = 0;  ///< > 0: part of that object (its value in object masks).

  static Primitive Sphere(const cv::Vec3d& center_m, double radius_m);
  static Primitive Ellipsoid(const cv::Vec3d& center_m, const cv::Matx33d& rotation,
                             const cv::Vec3d& semi_axes_m);
  static Primitive Capsule(const cv::Vec3d& a_m, const cv::Vec3d& b_m, double radius_m);
  static Primitive Box(const cv::Vec3d& center_m, const cv::Matx33d& rotation,
                       const cv::Vec3d& half_extents_m);
  /// Axis along the local y axis, i.e. rotation * (0, 1, 0).
  static Primitive Cylinder(const cv::Vec3d& center_m, const cv::Matx33d& rotation, double radius_m,
                            double half_height_m);
  static Primitive Plane(const cv::Vec3d& point_m, const cv::Vec3d& normal);

  Primitive WithAlbedo(const cv::Vec3f& albedo) const;
  Primitive WithLabels(int hand, int person) const;
  /// A copy labelled as part of object `object` (hand and person labels kept).
  Primitive WithObject(int object) const;

  /// The same solid after P' = R P + T.
  Primitive Transformed(const Extrinsics& e) const;
  /// Bounding sphere (centre, radius); nullopt for planes (unbounded).
  std::optional<std::pair<cv::Vec3d, double>> BoundingSphere() const;

  std::vector<std::string> Validate() const;
};

/// First intersection of the ray origin + t dir (t > 0; dir need not be unit) with the solid's
/// surface, as the ray parameter t. nullopt when the ray misses.
std::optional<double> IntersectRay(const Primitive& p, const cv::Vec3d& origin_m,
                                   const cv::Vec3d& dir);

/// Outward unit normal at (or near) a surface point.
cv::Vec3d SurfaceNormal(const Primitive& p, const cv::Vec3d& point_m);

/// Signed distance of a point to the surface, metres: negative inside. Exact for every shape but
/// the ellipsoid, where it is the first-order estimate (|q| - 1) / |grad|q|| with q the point in
/// unit-sphere coordinates (exact on the surface, within a few percent within a centimetre of it).
double SignedDistance(const Primitive& p, const cv::Vec3d& point_m);

/// Rotation about an axis by an angle (Rodrigues). `axis` need not be unit; zero axis gives
/// identity.
cv::Matx33d AxisAngle(const cv::Vec3d& axis, double angle_rad);

}  // namespace rgbdhand
