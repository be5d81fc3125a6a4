// PipelineConfig <-> YAML (yaml-cpp). Every field is listed once, in Visit() below; the writer, the
// reader and the key=value override are three visitors over that one list, so a new field cannot be
// printed but not read, or read under another name.

#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "io/file_storage_check.h"
#include "rgbdhand/error.h"
#include "rgbdhand/pipeline_config.h"

namespace rgbdhand {
namespace {

// ---- Enum names ------------------------------------------------------------------------------

template <class E>
struct EnumNames;

template <>
struct EnumNames<SegmentMethod> {
  static std::string Name(SegmentMethod m) { return ToString(m); }
  static std::optional<SegmentMethod> Parse(const std::string& s) { return SegmentMethodFromString(s); }
  static std::vector<std::string> All() { return SegmentMethodNames(); }
};
template <>
struct EnumNames<PalmCenterMethod> {
  static std::string Name(PalmCenterMethod m) { return ToString(m); }
  static std::optional<PalmCenterMethod> Parse(const std::string& s) { return PalmCenterMethodFromString(s); }
  static std::vector<std::string> All() { return {"dt", "erosion"}; }
};
template <>
struct EnumNames<FingerMethod> {
  static std::string Name(FingerMethod m) { return ToString(m); }
  static std::optional<FingerMethod> Parse(const std::string& s) { return FingerMethodFromString(s); }
  static std::vector<std::string> All() { return {"threshold", "lasso"}; }
};
template <>
struct EnumNames<PointingMethod> {
  static std::string Name(PointingMethod m) { return ToString(m); }
  static std::optional<PointingMethod> Parse(const std::string& s) { return PointingMethodFromString(s); }
  static std::vector<std::string> All() { return PointingMethodNames(); }
};
template <>
struct EnumNames<PlaneMode> {
  static std::string Name(PlaneMode m) { return ToString(m); }
  static std::optional<PlaneMode> Parse(const std::string& s) { return PlaneModeFromString(s); }
  static std::vector<std::string> All() { return {"none", "fit", "given"}; }
};
template <>
struct EnumNames<UpperBodySource> {
  static std::string Name(UpperBodySource m) { return ToString(m); }
  static std::optional<UpperBodySource> Parse(const std::string& s) { return UpperBodySourceFromString(s); }
  static std::vector<std::string> All() { return {"off", "depth", "color"}; }
};
template <>
struct EnumNames<SkinMethod> {
  static std::string Name(SkinMethod m) { return ToString(m); }
  static std::optional<SkinMethod> Parse(const std::string& s) {
    try {
      return SkinMethodFromString(s);
    } catch (const Error&) {
      return std::nullopt;
    }
  }
  static std::vector<std::string> All() {
    std::vector<std::string> out;
    for (const SkinMethod m : AllSkinMethods()) out.push_back(ToString(m));
    return out;
  }
};

std::string JoinNames(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// ---- The one list of fields -------------------------------------------------------------------
// V provides: Section(name, comment, fn) and Field(name, value&).

template <class V>
void Visit(V& v, HoleFillParams& p) {
  v.Field("max_iterations", p.max_iterations);
  v.Field("window_px", p.window_px);
}
template <class V>
void Visit(V& v, ColorAtDepthParams& p) {
  v.Field("bilinear", p.bilinear);
  v.Field("check_occlusion", p.check_occlusion);
  v.Field("occlusion_grid_px", p.occlusion_grid_px);
  v.Field("occlusion_tolerance_m", p.occlusion_tolerance_m);
}
template <class V>
void Visit(V& v, SkinParams& p) {
  v.Field("method", p.method);
  v.Section("hsv", "", [&] {
    v.Field("hue_min", p.hsv.hue_min);
    v.Field("hue_max", p.hsv.hue_max);
    v.Field("sat_min", p.hsv.sat_min);
    v.Field("sat_max", p.hsv.sat_max);
    v.Field("val_min", p.hsv.val_min);
    v.Field("val_max", p.hsv.val_max);
  });
  v.Section("ycbcr", "", [&] {
    v.Field("mean_cb", p.ycbcr.mean_cb);
    v.Field("mean_cr", p.ycbcr.mean_cr);
    v.Field("cov_cb_cb", p.ycbcr.cov_cb_cb);
    v.Field("cov_cb_cr", p.ycbcr.cov_cb_cr);
    v.Field("cov_cr_cr", p.ycbcr.cov_cr_cr);
    v.Field("threshold_start", p.ycbcr.threshold_start);
    v.Field("threshold_min", p.ycbcr.threshold_min);
    v.Field("threshold_step", p.ycbcr.threshold_step);
  });
  v.Section("grey", "", [&] {
    v.Field("fix_min", p.grey.fix_min);
    v.Field("fix_max", p.grey.fix_max);
    v.Field("fixhue_min", p.grey.fixhue_min);
    v.Field("fixhue_max", p.grey.fixhue_max);
    v.Field("w1", p.grey.w1);
    v.Field("w2", p.grey.w2);
    v.Field("min_sample_px", p.grey.min_sample_px);
  });
  v.Section("histogram", "", [&] { v.Field("theta", p.histogram.theta); });
  v.Section("forest", "", [&] {
    v.Field("threshold", p.forest.threshold);
    v.Field("grabcut_iterations", p.forest.grabcut_iterations);
    v.Field("sure_skin", p.forest.sure_skin);
    v.Field("sure_background", p.forest.sure_background);
    v.Field("adaptive_max", p.forest.adaptive_max);
  });
  v.Section("post", "", [&] {
    v.Field("open_px", p.post.open_px);
    v.Field("close_px", p.post.close_px);
    v.Field("min_blob_fraction", p.post.min_blob_fraction);
  });
}
template <class V>
void Visit(V& v, HandShapeParams& p) {
  v.Field("closing_kernel_px", p.closing_kernel_px);
  v.Field("min_chain_fraction", p.min_chain_fraction);
  v.Field("keep_only_longest", p.keep_only_longest);
  v.Field("fill_holes", p.fill_holes);
  v.Field("min_blob_area_px", p.min_blob_area_px);
  v.Field("palm_center", p.palm_center);
  v.Field("dt_plateau_fraction", p.dt_plateau_fraction);
  v.Field("palm_center_wrist_shift_palm_radii", p.palm_center_wrist_shift_palm_radii);
  v.Field("palm_center_from_wrist_palm_radii", p.palm_center_from_wrist_palm_radii);
  v.Field("palm_depth_offset_m", p.palm_depth_offset_m);
  v.Field("palm_surface_ring_from", p.palm_surface_ring_from);
  v.Field("erosion_stop_fraction", p.erosion_stop_fraction);
  v.Field("cut_wrist", p.cut_wrist);
  v.Field("wrist_cut_palm_radii", p.wrist_cut_palm_radii);
  v.Field("wrist_narrowing_fraction", p.wrist_narrowing_fraction);
  v.Field("wrist_cut_max_palm_radii", p.wrist_cut_max_palm_radii);
  v.Field("wrist_crease_m", p.wrist_crease_m);
  v.Field("wrist_crease_before_palm_radii", p.wrist_crease_before_palm_radii);
  v.Field("wrist_crease_beyond_palm_radii", p.wrist_crease_beyond_palm_radii);
  v.Field("wrist_step_m", p.wrist_step_m);
  v.Field("wrist_step_from_palm_radii", p.wrist_step_from_palm_radii);
  v.Field("wrist_step_max_removed_palm_radii", p.wrist_step_max_removed_palm_radii);
  v.Field("min_forearm_palm_radii", p.min_forearm_palm_radii);
  v.Field("min_forearm_palm_radii_unhinted", p.min_forearm_palm_radii_unhinted);
}
template <class V>
void Visit(V& v, SegmentationParams& p) {
  v.Field("method", p.method);
  v.Field("find_people", p.find_people);
  v.Field("fill_edge_holes_px", p.fill_edge_holes_px);
  v.Field("edge_holes_connectivity", p.edge_holes_connectivity);
  v.Field("palm_holes_connectivity", p.palm_holes_connectivity);
  v.Field("palm_holes_max_radius_px", p.palm_holes_max_radius_px);
  v.Field("tight_edges", p.tight_edges);
  v.Field("tight_silhouette", p.tight_silhouette);
  v.Section("planes", "floor and ceiling removal before people are grown", [&] {
    v.Field("enabled", p.planes.enabled);
    v.Field("max_planes", p.planes.max_planes);
    v.Field("max_tilt_deg", p.planes.max_tilt_deg);
    v.Field("inlier_m", p.planes.inlier_m);
    v.Field("min_inlier_fraction", p.planes.min_inlier_fraction);
    v.Field("iterations", p.planes.iterations);
    v.Field("sample_step_px", p.planes.sample_step_px);
  });
  v.Section("people", "people as grown depth layers (depth-histogram peaks)", [&] {
    PersonParams& q = p.people;
    v.Field("min_depth_m", q.min_depth_m);
    v.Field("max_depth_m", q.max_depth_m);
    v.Field("bin_width_m", q.bin_width_m);
    v.Field("bin_width_units", q.bin_width_units);
    v.Field("smooth_radius_bins", q.smooth_radius_bins);
    v.Field("min_peak_px", q.min_peak_px);
    v.Field("max_peaks", q.max_peaks);
    v.Field("density_cell_px", q.density_cell_px);
    v.Field("grow_step_m", q.grow_step_m);
    v.Field("grow_step_units", q.grow_step_units);
    v.Field("min_area_m2", q.min_area_m2);
    v.Field("min_height_m", q.min_height_m);
    v.Field("max_width_m", q.max_width_m);
    v.Field("max_height_m", q.max_height_m);
    v.Field("max_depth_extent_m", q.max_depth_extent_m);
    v.Field("max_extent_per_width", q.max_extent_per_width);
    v.Field("min_plane_rms_m", q.min_plane_rms_m);
    v.Field("min_area_fraction", q.min_area_fraction);
    v.Field("max_area_fraction", q.max_area_fraction);
    v.Field("attach_margin_m", q.attach_margin_m);
    v.Field("attach_margin_fraction", q.attach_margin_fraction);
    v.Field("merge_step_m", q.merge_step_m);
    v.Field("merge_gap_m", q.merge_gap_m);
    v.Field("merge_step_units", q.merge_step_units);
    v.Field("min_part_px", q.min_part_px);
    v.Field("max_people", q.max_people);
  });
  v.Section("candidates", "hand candidates: nearest (skin) points of each person", [&] {
    CandidateParams& q = p.candidates;
    v.Field("max_hands_per_person", q.max_hands_per_person);
    v.Field("max_hands_per_person_relative", q.max_hands_per_person_relative);
    v.Field("robust_window_px", q.robust_window_px);
    v.Field("min_protrusion_m", q.min_protrusion_m);
    v.Field("min_protrusion_units", q.min_protrusion_units);
    v.Field("second_protrusion_m", q.second_protrusion_m);
    v.Field("max_attempts", q.max_attempts);
    v.Field("arm_exclusion_m", q.arm_exclusion_m);
    v.Field("second_shadow_m", q.second_shadow_m);
    v.Field("arm_end_gap_m", q.arm_end_gap_m);
    v.Field("max_below_top_m", q.max_below_top_m);
    v.Field("separation_m", q.separation_m);
    v.Field("separation_fraction", q.separation_fraction);
    v.Field("min_hand_px", q.min_hand_px);
    v.Field("min_hand_area_m2", q.min_hand_area_m2);
    v.Field("min_skin_px", q.min_skin_px);
    v.Field("max_palm_radius_m", q.max_palm_radius_m);
    v.Field("max_palm_radius_fraction", q.max_palm_radius_fraction);
    v.Field("max_hand_area_m2", q.max_hand_area_m2);
    v.Field("max_exit_sectors", q.max_exit_sectors);
  });
  v.Section("band", "method band: depth band around the hand (contour paper, Alg. 1)", [&] {
    v.Field("offset_m", p.band.offset_m);
    v.Field("offset_units", p.band.offset_units);
    v.Field("half_body_m", p.band.half_body_m);
    v.Field("half_body_fraction", p.band.half_body_fraction);
  });
  v.Section("rect", "method rect: rectangle around the palm (fusion paper, formula 10)", [&] {
    v.Field("half_size_m", p.rect.half_size_m);
    v.Field("half_size_fraction", p.rect.half_size_fraction);
    v.Field("threshold_m", p.rect.threshold_m);
    v.Field("threshold_units", p.rect.threshold_units);
  });
  v.Section("sphere", "method sphere: points within a radius of the nearest point", [&] {
    v.Field("radius_m", p.sphere.radius_m);
    v.Field("radius_fraction", p.sphere.radius_fraction);
    v.Field("radius_units", p.sphere.radius_units);
    v.Field("hold_palm", p.sphere.hold_palm);
    v.Field("hold_palm_min_m", p.sphere.hold_palm_min_m);
  });
  v.Section("grow", "methods grow and sphere-grow: seed growing", [&] {
    v.Field("step_m", p.grow.step_m);
    v.Field("step_units", p.grow.step_units);
    v.Field("max_radius_m", p.grow.max_radius_m);
    v.Field("max_radius_fraction", p.grow.max_radius_fraction);
  });
  v.Section("fuse", "skin fusion (with the skin stage on)", [&] {
    v.Field("skin_dilate_px", p.fuse.skin_dilate_px);
    v.Field("min_kept_fraction", p.fuse.min_kept_fraction);
  });
  v.Section("color_rim", "the silhouette's rim decided by colour where the depth was lost", [&] {
    v.Field("enabled", p.color_rim.enabled);
    v.Field("window_px", p.color_rim.window_px);
    v.Field("min_margin", p.color_rim.min_margin);
    v.Field("min_relative_margin", p.color_rim.min_relative_margin);
    v.Field("wrist_guard_px", p.color_rim.wrist_guard_px);
    v.Field("min_color_px_per_depth_px", p.color_rim.min_color_px_per_depth_px);
  });
  v.Section("shape", "de-noising, palm centre, wrist cut", [&] { Visit(v, p.shape); });
}
template <class V>
void Visit(V& v, FingerParams& p) {
  v.Field("method", p.method);
  v.Field("threshold", p.threshold);
  v.Field("rope_length", p.rope_length);
  v.Field("min_tip", p.min_tip);
  v.Field("min_height", p.min_height);
  v.Field("min_mean_width", p.min_mean_width);
  v.Field("rise_eps", p.rise_eps);
  v.Field("tip_band", p.tip_band);
  v.Field("wrist_margin_deg", p.wrist_margin_deg);
  v.Field("max_fingers", p.max_fingers);
  v.Field("block_ratio", p.block_ratio);
  v.Field("notch_depth", p.notch_depth);
  v.Field("finger_width_m", p.finger_width_m);
}
template <class V>
void Visit(V& v, PointingParams& p) {
  v.Field("method", p.method);
  v.Field("extremity_radius_weight", p.extremity_radius_weight);
  v.Field("histogram_bins", p.histogram_bins);
  v.Field("max_points", p.max_points);
  v.Field("finger_length_m", p.finger_length_m);
  v.Field("finger_exclusion_palm_radii", p.finger_exclusion_palm_radii);
  v.Field("finger_halfwidth_palm_radii", p.finger_halfwidth_palm_radii);
  v.Field("min_finger_points", p.min_finger_points);
  v.Field("finger_radius_m", p.finger_radius_m);
  v.Field("finger_fit_length_m", p.finger_fit_length_m);
  v.Field("finger_fit_px", p.finger_fit_px);
  v.Field("finger_tip_radius_m", p.finger_tip_radius_m);
  v.Field("finger_base_radius_m", p.finger_base_radius_m);
  v.Field("hand_reach_m", p.hand_reach_m);
  v.Field("max_tip_depth_jump_m", p.max_tip_depth_jump_m);
  v.Field("image_constrained", p.image_constrained);
  v.Field("image_constrained_min_deg", p.image_constrained_min_deg);
  v.Field("color_refine", p.color_refine);
  v.Field("color_min_contrast", p.color_min_contrast);
  v.Field("color_max_turn_deg", p.color_max_turn_deg);
  v.Field("color_min_resolution_ratio", p.color_min_resolution_ratio);
}
template <class V>
void Visit(V& v, TrackerParams& p);  // tracking params: below, next to the tracker's own fields

template <class V>
void Visit(V& v, PipelineConfig& c) {
  v.Section("hole_filling", "depth holes filled with the mode of the 5x5 neighbourhood", [&] {
    v.Field("enabled", c.hole_filling.enabled);
    v.Section("params", "", [&] { Visit(v, c.hole_filling.params); });
  });
  v.Section("registration", "colour sampled at depth resolution (kept in the result)", [&] {
    v.Field("enabled", c.registration.enabled);
    v.Section("params", "", [&] { Visit(v, c.registration.params); });
  });
  v.Section("skin", "skin detection on the colour frame: skin candidates and fusion", [&] {
    v.Field("enabled", c.skin.enabled);
    v.Field("model", c.skin.model);
    v.Section("params", "", [&] { Visit(v, c.skin.params); });
  });
  v.Section("segmentation", "people and hands (docs/segmentation.md)", [&] { Visit(v, c.segmentation); });
  v.Section("features", "contour curve and fingertips (docs/gestures.md)", [&] {
    v.Field("enabled", c.features.enabled);
    v.Section("curve", "", [&] { v.Field("step_deg", c.features.curve.step_deg); });
    v.Section("fingers", "", [&] { Visit(v, c.features.fingers); });
  });
  v.Section("classification", "gesture: a trained model, or the finger-count rule when model is empty", [&] {
    v.Field("enabled", c.classification.enabled);
    v.Field("model", c.classification.model);
    v.Field("min_confidence", c.classification.min_confidence);
  });
  v.Section("pointing", "pointing rays and what they hit (docs/pointing.md)", [&] {
    v.Field("enabled", c.pointing.enabled);
    v.Field("gestures", c.pointing.gestures);
    v.Field("one_finger", c.pointing.one_finger);
    v.Field("max_candidate_fingers", c.pointing.max_candidate_fingers);
    v.Section("params", "", [&] { Visit(v, c.pointing.params); });
    v.Field("plane", c.pointing.plane);
    v.Field("given_plane", c.pointing.given_plane);
    v.Section("plane_fit", "", [&] {
      v.Field("inlier_m", c.pointing.plane_fit.inlier_m);
      v.Field("iterations", c.pointing.plane_fit.iterations);
      v.Field("sample_step_px", c.pointing.plane_fit.sample_step_px);
      v.Field("seed", c.pointing.plane_fit.seed);
    });
    v.Field("march", c.pointing.march);
    v.Section("ray", "", [&] {
      v.Field("start_m", c.pointing.ray.start_m);
      v.Field("max_m", c.pointing.ray.max_m);
      v.Field("step_m", c.pointing.ray.step_m);
      v.Field("tolerance_m", c.pointing.ray.tolerance_m);
    });
    v.Field("region_step_m", c.pointing.region_step_m);
  });
  v.Section("objects", "objects held in the hand: region, distance, category (docs/objects.md)", [&] {
    v.Field("enabled", c.objects.enabled);
    v.Field("model", c.objects.model);
    v.Section("segment", "used without a model (a model brings its own)", [&] {
      ForEachField(c.objects.segment, [&](const char* name, auto& field) { v.Field(name, field); });
    });
    v.Field("min_confidence", c.objects.min_confidence);
  });
  v.Section("skeleton", "upper-body skeletons, hands tied to people and arms (docs/skeleton.md)", [&] {
    v.Field("enabled", c.skeleton.enabled);
    v.Field("cascade", c.skeleton.cascade);
    v.Section("params", "", [&] {
      ForEachField(c.skeleton.params, [&](const char* name, auto& field) { v.Field(name, field); });
    });
  });
  v.Section("tracking", "Kalman tracking, stable ids, gesture smoothing, events (docs/tracking.md)", [&] {
    v.Field("enabled", c.tracking.enabled);
    v.Section("params", "", [&] { Visit(v, c.tracking.params); });
    v.Field("people", c.tracking.people);
    v.Section("people_params", "the same tracker for whole people (stable person ids)",
              [&] { Visit(v, c.tracking.people_params); });
  });
}

// ---- Writer ----------------------------------------------------------------------------------

class Writer {
 public:
  explicit Writer(YAML::Emitter& out) : out_(out) {}
  void Section(const char* name, const char* comment, const std::function<void()>& fn) {
    out_ << YAML::Key << name;
    if (comment && *comment) out_ << YAML::Comment(comment);
    out_ << YAML::Value << YAML::BeginMap;
    fn();
    out_ << YAML::EndMap;
  }
  template <class T>
  void Field(const char* name, T& value) {
    out_ << YAML::Key << name << YAML::Value;
    if constexpr (std::is_enum_v<T>) {
      out_ << EnumNames<T>::Name(value);
    } else if constexpr (std::is_same_v<T, cv::Vec4d>) {
      out_ << YAML::Flow << YAML::BeginSeq << value[0] << value[1] << value[2] << value[3] << YAML::EndSeq;
    } else if constexpr (std::is_same_v<T, std::string>) {
      out_ << YAML::DoubleQuoted << value;
    } else {
      out_ << value;
    }
  }

 private:
  YAML::Emitter& out_;
};

// ---- Reader ----------------------------------------------------------------------------------

std::string YamlTypeName(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Map: return "a map";
    case YAML::NodeType::Sequence: return "a list";
    case YAML::NodeType::Scalar: return "'" + n.Scalar() + "'";
    case YAML::NodeType::Null: return "empty";
    default: return "undefined";
  }
}

class Reader {
 public:
  Reader(const YAML::Node& root, std::string source) : source_(std::move(source)) { stack_.push_back(root); }

  void Section(const char* name, const char*, const std::function<void()>& fn) {
    const YAML::Node parent = stack_.back();
    const std::string key = Key(name);
    if (!parent.IsMap() || !parent[name]) return;
    const YAML::Node node = parent[name];
    if (!node.IsMap()) Fail(key, "must be a map of keys (got " + YamlTypeName(node) + ")");
    seen_.insert(key);
    path_.push_back(name);
    stack_.push_back(node);
    fn();
    stack_.pop_back();
    path_.pop_back();
  }

  template <class T>
  void Field(const char* name, T& value) {
    const YAML::Node parent = stack_.back();
    if (!parent.IsMap() || !parent[name]) return;
    const std::string key = Key(name);
    seen_.insert(key);
    const YAML::Node node = parent[name];
    try {
      if constexpr (std::is_enum_v<T>) {
        const std::string s = node.as<std::string>();
        const auto parsed = EnumNames<T>::Parse(s);
        if (!parsed) Fail(key, "unknown name '" + s + "' (one of: " + JoinNames(EnumNames<T>::All()) + ")");
        value = *parsed;
      } else if constexpr (std::is_same_v<T, cv::Vec4d>) {
        if (!node.IsSequence() || node.size() != 4) Fail(key, "must be a list of 4 numbers [nx, ny, nz, d]");
        for (int i = 0; i < 4; ++i) value[i] = node[i].as<double>();
      } else {
        if (!node.IsScalar()) Fail(key, "must be a single value (got " + YamlTypeName(node) + ")");
        value = node.as<T>();
      }
    } catch (const YAML::Exception&) {
      Fail(key, std::string("cannot be read as ") + TypeName<T>() + " (got " + YamlTypeName(node) + ")");
    }
  }

  /// Every key of the document that no Field/Section consumed.
  void CheckUnknown(const YAML::Node& node, const std::string& prefix) const {
    if (!node.IsMap()) return;
    for (const auto& kv : node) {
      if (!kv.first.IsScalar()) {
        throw InvalidArgument(source_ + ": a key " + (prefix.empty() ? "" : "under '" + prefix + "' ") +
                              "is a " + YamlTypeName(kv.first) + ", not a name");
      }
      const std::string key = prefix.empty() ? kv.first.as<std::string>() : prefix + "." + kv.first.as<std::string>();
      if (!seen_.count(key)) {
        throw InvalidArgument(source_ + ": unknown key '" + key + "' (rgbdhand run --print-config lists every key)");
      }
      CheckUnknown(kv.second, key);
    }
  }

 private:
  template <class T>
  static const char* TypeName() {
    if constexpr (std::is_same_v<T, bool>) return "true/false";
    if constexpr (std::is_integral_v<T>) return "an integer";
    if constexpr (std::is_floating_point_v<T>) return "a number";
    return "text";
  }
  std::string Key(const char* name) const {
    std::string k;
    for (const std::string& p : path_) k += p + ".";
    return k + name;
  }
  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    throw InvalidArgument(source_ + ": " + key + " " + what);
  }

  std::string source_;
  std::vector<YAML::Node> stack_;
  std::vector<std::string> path_;
  std::set<std::string> seen_;
};

// ---- Key lister ------------------------------------------------------------------------------

class KeyLister {
 public:
  void Section(const char* name, const char*, const std::function<void()>& fn) {
    path_.push_back(name);
    fn();
    path_.pop_back();
  }
  template <class T>
  void Field(const char* name, T&) {
    std::string k;
    for (const std::string& p : path_) k += p + ".";
    keys.push_back(k + name);
  }
  std::vector<std::string> keys;

 private:
  std::vector<std::string> path_;
};

// ---- Tracking fields ---------------------------------------------------------------------------

template <class V>
void Visit(V& v, TrackerParams& p) {
  v.Field("gate_m", p.gate_m);
  v.Field("gate_sigmas", p.gate_sigmas);
  v.Field("max_gate_m", p.max_gate_m);
  v.Field("person_mismatch_m", p.person_mismatch_m);
  v.Field("confirm_hits", p.confirm_hits);
  v.Field("tentative_max_missed", p.tentative_max_missed);
  v.Field("max_coast_frames", p.max_coast_frames);
  v.Field("max_tracks", p.max_tracks);
  v.Field("process_noise_accel", p.process_noise_accel);
  v.Field("measurement_noise_m", p.measurement_noise_m);
  v.Field("initial_velocity_sigma_mps", p.initial_velocity_sigma_mps);
  v.Field("nominal_dt_s", p.nominal_dt_s);
  v.Field("max_dt_s", p.max_dt_s);
  v.Field("gesture_window", p.gesture_window);
  v.Field("gesture_min_share", p.gesture_min_share);
  v.Field("gesture_min_frames", p.gesture_min_frames);
  v.Field("point_at_min_frames", p.point_at_min_frames);
  v.Field("point_at_radius_m", p.point_at_radius_m);
}

}  // namespace

std::string PipelineConfigToYaml(const PipelineConfig& config) {
  PipelineConfig copy = config;
  YAML::Emitter out;
  out.SetDoublePrecision(10);
  out << YAML::Comment("rgbdhand run configuration: every key with its default (rgbdhand run --print-config).") << YAML::Newline
      << YAML::Comment("Keep the keys you change; the others take their defaults. Units are in the key names.")
      << YAML::Newline;
  out << YAML::BeginMap;
  Writer w(out);
  Visit(w, copy);
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

void ApplyPipelineYaml(PipelineConfig& config, const std::string& yaml, const std::string& source) {
  if (const std::string problem = internal::TextProblem(yaml); !problem.empty()) {
    throw InvalidArgument(source + ": not a configuration: " + problem);
  }
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    throw InvalidArgument(source + ": not valid YAML: " + e.what());
  }
  if (root.IsNull()) return;  // an empty file: all defaults
  if (!root.IsMap()) throw InvalidArgument(source + ": the configuration must be a map of stages (got " + YamlTypeName(root) + ")");
  PipelineConfig updated = config;
  Reader r(root, source);
  Visit(r, updated);
  r.CheckUnknown(root, "");
  ThrowIfInvalid(updated.Validate(), source);
  config = std::move(updated);
}

PipelineConfig LoadPipelineConfig(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read the configuration file " + path.string());
  std::stringstream ss;
  ss << in.rdbuf();
  PipelineConfig config;
  ApplyPipelineYaml(config, ss.str(), path.string());
  return config;
}

void ApplyPipelineOverride(PipelineConfig& config, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw InvalidArgument("--set '" + assignment + "': expected KEY=VALUE, for example segmentation.sphere.radius_m=0.12");
  }
  const std::string key = assignment.substr(0, eq);
  const std::string value = assignment.substr(eq + 1);
  // Build the nested YAML document key: value and apply it like a file.
  std::vector<std::string> parts;
  std::stringstream ks(key);
  for (std::string part; std::getline(ks, part, '.');) {
    if (part.empty()) throw InvalidArgument("--set '" + assignment + "': empty part in the key");
    parts.push_back(part);
  }
  YAML::Node leaf;
  try {
    leaf = YAML::Load(value.empty() ? "\"\"" : value);
  } catch (const YAML::Exception& e) {
    throw InvalidArgument("--set '" + assignment + "': the value is not valid YAML: " + e.what());
  }
  YAML::Node doc = leaf;
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    YAML::Node parent(YAML::NodeType::Map);
    parent[*it] = doc;
    doc = parent;
  }
  YAML::Emitter out;
  out << doc;
  ApplyPipelineYaml(config, out.c_str(), "--set " + key);
}

std::vector<std::string> PipelineConfigKeys() {
  PipelineConfig c;
  KeyLister lister;
  Visit(lister, c);
  return lister.keys;
}

}  // namespace rgbdhand
