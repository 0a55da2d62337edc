#include "mvcnet/pose/odometry_config.h"

namespace mvcnet::pose {

OdometryOptions read_odometry_options(config::Section s) {
  OdometryOptions o;
  const std::string objective = s.choice("objective", to_string(o.objective), {"dvo", "joint"});
  o.objective = objective == "dvo" ? Objective::kDvo : Objective::kJoint;
  o.geometric_weight = s.number("geometric_weight", o.geometric_weight, 1e-6, 1e6);
  o.levels = s.integer("levels", o.levels, 1, 8);
  o.max_iterations = s.integers("max_iterations", o.max_iterations, 1, 1000);
  o.precision = s.number("precision", o.precision, 0, 1);
  o.nu = s.number("nu", o.nu, 1e-3, 1e6);
  o.min_depth = s.number("min_depth", o.min_depth, 0, 100);
  o.max_depth = s.number("max_depth", o.max_depth, 0, 1000);
  if (o.max_depth <= o.min_depth)
    throw config::ConfigError(s.where("max_depth") + " must be above min_depth");
  o.occlusion_ratio = s.number("occlusion_ratio", o.occlusion_ratio, 0, 1);
  o.use_depth = s.boolean("use_depth", o.use_depth);
  o.min_residuals = s.integer("min_residuals", o.min_residuals, 6, 100000000);
  o.max_translation = s.number("max_translation", o.max_translation, 0, 1000);
  o.max_rotation_deg = s.number("max_rotation_deg", o.max_rotation_deg, 0, 180);
  o.min_level_size = s.integer("min_level_size", o.min_level_size, 4, 10000);
  o.finest_level = s.integer("finest_level", o.finest_level, -1, 7);
  o.subsample = s.integers("subsample", o.subsample, 1, 16);
  o.compensate_depth_delay = s.boolean("compensate_depth_delay", o.compensate_depth_delay);
  o.max_delay_interval = s.number("max_delay_interval", o.max_delay_interval, 0, 10);
  return o;
}

GraphOptions read_graph_options(config::Section s) {
  GraphOptions g;
  g.enabled = s.boolean("enabled", g.enabled);
  g.min_valid_ratio = s.number("min_valid_ratio", g.min_valid_ratio, 0, 1);
  g.align_consecutive = s.boolean("align_consecutive", g.align_consecutive);
  g.max_disagreement = s.number("max_disagreement", g.max_disagreement, 0, 1000);
  g.max_disagreement_deg = s.number("max_disagreement_deg", g.max_disagreement_deg, 0, 180);
  g.loop_max_distance = s.number("loop_max_distance", g.loop_max_distance, 0, 1000);
  g.loop_max_angle_deg = s.number("loop_max_angle_deg", g.loop_max_angle_deg, 0, 180);
  g.loop_candidates = s.integer("loop_candidates", g.loop_candidates, 0, 1000);
  g.loop_min_seconds = s.number("loop_min_seconds", g.loop_min_seconds, 0, 1e9);
  g.max_iterations = s.integer("max_iterations", g.max_iterations, 1, 100000);
  return g;
}

TrackerOptions read_tracker_options(config::Section s) {
  TrackerOptions t;
  t.radius = s.integer("radius", t.radius, 0, 100000);
  t.min_valid_ratio = s.number("min_valid_ratio", t.min_valid_ratio, 0, 1);
  t.odometry = read_odometry_options(s.section("odometry"));
  t.graph = read_graph_options(s.section("graph"));
  return t;
}

}  // namespace mvcnet::pose
