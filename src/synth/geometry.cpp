#include "rgbdhand/synth_geometry.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "rgbdhand/error.h"
#include "synth/intersect.h"

namespace rgbdhand {

std::string ToString(PrimitiveShape shape) {
  switch (shape) {
    case PrimitiveShape::kSphere:
      return "sphere";
    case PrimitiveShape::kEllipsoid:
      return "ellipsoid";
    case PrimitiveShape::kCapsule:
      return "capsule";
    case PrimitiveShape::kBox:
      return "box";
    case PrimitiveShape::kCylinder:
      return "cylinder";
    case PrimitiveShape::kPlane:
      return "plane";
  }
  return "unknown";
}

Primitive Primitive::Sphere(const cv::Vec3d& center_m, double radius_m) {
  Primitive p;
  p.shape = PrimitiveShape::kSphere;
  p.center_m = center_m;
  p.radius_m = radius_m;
  return p;
}

Primitive Primitive::Ellipsoid(const cv::Vec3d& center_m, const cv::Matx33d& rotation,
                               const cv::Vec3d& semi_axes_m) {
  Primitive p;
  p.shape = PrimitiveShape::kEllipsoid;
  p.center_m = center_m;
  p.rotation = rotation;
  p.size_m = semi_axes_m;
  return p;
}

Primitive Primitive::Capsule(const cv::Vec3d& a_m, const cv::Vec3d& b_m, double radius_m) {
  Primitive p;
  p.shape = PrimitiveShape::kCapsule;
  p.center_m = a_m;
  p.end_m = b_m;
  p.radius_m = radius_m;
  return p;
}

Primitive Primitive::Box(const cv::Vec3d& center_m, const cv::Matx33d& rotation,
                         const cv::Vec3d& half_extents_m) {
  Primitive p;
  p.shape = PrimitiveShape::kBox;
  p.center_m = center_m;
  p.rotation = rotation;
  p.size_m = half_extents_m;
  return p;
}

Primitive Primitive::Cylinder(const cv::Vec3d& center_m, const cv::Matx33d& rotation,
                              double radius_m, double half_height_m) {
  Primitive p;
  p.shape = PrimitiveShape::kCylinder;
  p.center_m = center_m;
  p.rotation = rotation;
  p.radius_m = radius_m;
  p.half_height_m = half_height_m;
  return p;
}

Primitive Primitive::Plane(const cv::Vec3d& point_m, const cv::Vec3d& normal) {
  Primitive p;
  p.shape = PrimitiveShape::kPlane;
  p.center_m = point_m;
  const double n = cv::norm(normal);
  p.normal = n > 0 ? normal / n : normal;
  return p;
}

Primitive Primitive::WithAlbedo(const cv::Vec3f& albedo) const {
  Primitive p = *this;
  p.albedo_bgr = albedo;
  return p;
}

Primitive Primitive::WithLabels(int hand, int person) const {
  Primitive p = *this;
  p.hand_id = hand;
  p.person_id = person;
  return p;
}

Primitive Primitive::WithObject(int object) const {
  Primitive p = *this;
  p.object_id = object;
  return p;
}

Primitive Primitive::Transformed(const Extrinsics& e) const {
  Primitive p = *this;
  p.center_m = e.rotation * center_m + e.translation_m;
  p.end_m = e.rotation * end_m + e.translation_m;
  p.rotation = e.rotation * rotation;
  p.normal = e.rotation * normal;
  return p;
}

std::optional<std::pair<cv::Vec3d, double>> Primitive::BoundingSphere() const {
  switch (shape) {
    case PrimitiveShape::kSphere:
      return std::make_pair(center_m, radius_m);
    case PrimitiveShape::kEllipsoid:
      return std::make_pair(center_m, std::max({size_m[0], size_m[1], size_m[2]}));
    case PrimitiveShape::kCapsule:
      return std::make_pair(0.5 * (center_m + end_m), 0.5 * cv::norm(end_m - center_m) + radius_m);
    case PrimitiveShape::kBox:
      return std::make_pair(center_m, cv::norm(size_m));
    case PrimitiveShape::kCylinder:
      return std::make_pair(center_m, std::hypot(radius_m, half_height_m));
    case PrimitiveShape::kPlane:
      return std::nullopt;
  }
  return std::nullopt;
}

std::vector<std::string> Primitive::Validate() const {
  std::vector<std::string> problems;
  const std::string name = ToString(shape);
  const auto finite = [](const cv::Vec3d& v) {
    return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]);
  };
  if (!finite(center_m) || !finite(end_m)) problems.push_back(name + ": non-finite position");
  switch (shape) {
    case PrimitiveShape::kSphere:
    case PrimitiveShape::kCapsule:
      if (!(radius_m > 0))
        problems.push_back(name + ": radius_m must be > 0 (got " + std::to_string(radius_m) + ")");
      break;
    case PrimitiveShape::kCylinder:
      if (!(radius_m > 0))
        problems.push_back(name + ": radius_m must be > 0 (got " + std::to_string(radius_m) + ")");
      if (!(half_height_m > 0)) problems.push_back(name + ": half_height_m must be > 0");
      break;
    case PrimitiveShape::kEllipsoid:
    case PrimitiveShape::kBox:
      if (!(size_m[0] > 0 && size_m[1] > 0 && size_m[2] > 0))
        problems.push_back(name + ": size_m must be > 0 on every axis");
      break;
    case PrimitiveShape::kPlane:
      if (!(std::abs(cv::norm(normal) - 1.0) < 1e-6))
        problems.push_back(name + ": normal must be a unit vector");
      break;
  }
  if (shape == PrimitiveShape::kEllipsoid || shape == PrimitiveShape::kBox ||
      shape == PrimitiveShape::kCylinder) {
    const cv::Matx33d should_be_eye = rotation.t() * rotation;
    if (cv::norm(should_be_eye - cv::Matx33d::eye(), cv::NORM_INF) > 1e-6 ||
        cv::determinant(rotation) < 0) {
      problems.push_back(name + ": rotation must be a proper rotation matrix");
    }
  }
  for (int i = 0; i < 3; ++i) {
    if (!(albedo_bgr[i] >= 0.0f && albedo_bgr[i] <= 1.0f)) {
      problems.push_back(name + ": albedo_bgr must be within [0, 1]");
      break;
    }
  }
  if (hand_id < 0 || hand_id > 255) problems.push_back(name + ": hand_id must be 0..255");
  if (person_id < 0 || person_id > 255) problems.push_back(name + ": person_id must be 0..255");
  if (object_id < 0 || object_id > 255) problems.push_back(name + ": object_id must be 0..255");
  return problems;
}

std::optional<double> IntersectRay(const Primitive& p, const cv::Vec3d& origin_m,
                                   const cv::Vec3d& dir) {
  // Move the primitive so that the ray starts at the origin, then use the renderer's intersectors.
  Extrinsics shift;
  shift.translation_m = -origin_m;
  const internal::PreparedPrimitive prepared = internal::Prepare(p.Transformed(shift));
  const double t = internal::Intersect(prepared, dir);
  if (t > 0 && std::isfinite(t)) return t;
  return std::nullopt;
}

cv::Vec3d SurfaceNormal(const Primitive& p, const cv::Vec3d& point_m) {
  return internal::Normal(p, point_m);
}

double SignedDistance(const Primitive& p, const cv::Vec3d& point_m) {
  switch (p.shape) {
    case PrimitiveShape::kSphere:
      return cv::norm(point_m - p.center_m) - p.radius_m;
    case PrimitiveShape::kCapsule: {
      const cv::Vec3d ba = p.end_m - p.center_m;
      const cv::Vec3d pa = point_m - p.center_m;
      const double h = std::clamp(pa.dot(ba) / ba.dot(ba), 0.0, 1.0);
      return cv::norm(pa - h * ba) - p.radius_m;
    }
    case PrimitiveShape::kEllipsoid: {
      const cv::Vec3d q = p.rotation.t() * (point_m - p.center_m);
      const cv::Vec3d q1(q[0] / p.size_m[0], q[1] / p.size_m[1], q[2] / p.size_m[2]);
      const cv::Vec3d q2(q1[0] / p.size_m[0], q1[1] / p.size_m[1], q1[2] / p.size_m[2]);
      const double k0 = cv::norm(q1);
      const double k1 = cv::norm(q2);
      if (k1 <= 0) return -std::min({p.size_m[0], p.size_m[1], p.size_m[2]});
      return k0 * (k0 - 1.0) / k1;
    }
    case PrimitiveShape::kBox: {
      const cv::Vec3d q = p.rotation.t() * (point_m - p.center_m);
      const cv::Vec3d d(std::abs(q[0]) - p.size_m[0], std::abs(q[1]) - p.size_m[1],
                        std::abs(q[2]) - p.size_m[2]);
      const cv::Vec3d outside(std::max(d[0], 0.0), std::max(d[1], 0.0), std::max(d[2], 0.0));
      return cv::norm(outside) + std::min(std::max({d[0], d[1], d[2]}), 0.0);
    }
    case PrimitiveShape::kCylinder: {
      const cv::Vec3d q = p.rotation.t() * (point_m - p.center_m);
      const double dr = std::hypot(q[0], q[2]) - p.radius_m;
      const double dy = std::abs(q[1]) - p.half_height_m;
      return std::min(std::max(dr, dy), 0.0) + std::hypot(std::max(dr, 0.0), std::max(dy, 0.0));
    }
    case PrimitiveShape::kPlane:
      return p.normal.dot(point_m - p.center_m);
  }
  return std::numeric_limits<double>::infinity();
}

cv::Matx33d AxisAngle(const cv::Vec3d& axis, double angle_rad) {
  const double n = cv::norm(axis);
  if (n <= 0) return cv::Matx33d::eye();
  const cv::Vec3d k = axis / n;
  const double c = std::cos(angle_rad);
  const double s = std::sin(angle_rad);
  const double v = 1.0 - c;
  return {c + k[0] * k[0] * v,        k[0] * k[1] * v - k[2] * s, k[0] * k[2] * v + k[1] * s,
          k[1] * k[0] * v + k[2] * s, c + k[1] * k[1] * v,        k[1] * k[2] * v - k[0] * s,
          k[2] * k[0] * v - k[1] * s, k[2] * k[1] * v + k[0] * s, c + k[2] * k[2] * v};
}

}  // namespace rgbdhand
