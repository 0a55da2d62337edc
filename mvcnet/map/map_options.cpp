#include "mvcnet/map/map_options.h"

namespace mvcnet::map {

MapOptions read_map_options(config::Section root) {
  MapOptions o;
  auto m = root.section("map");
  auto& v = o.volume;
  o.source = m.choice("source", o.source, {"fused", "single"});
  o.geometry = m.choice("geometry", o.geometry, {"keyframes", "all_frames"});
  v.voxel_size = m.number("voxel_size", v.voxel_size, 1e-3, 1.0);
  v.truncation = m.number("truncation", v.truncation, 1e-3, 10.0);
  if (v.truncation < v.voxel_size)
    throw config::ConfigError(m.where("truncation") + " must be at least voxel_size");
  v.depth_min = m.number("depth_min", v.depth_min, 0, 100);
  v.depth_max = m.number("depth_max", v.depth_max, 0, 100);
  if (v.depth_max <= v.depth_min)
    throw config::ConfigError(m.where("depth_max") + " must be above depth_min");
  v.probability_floor = m.number("probability_floor", v.probability_floor, 1e-30, 0.5);
  o.max_memory_gb = m.number("max_memory_gb", o.max_memory_gb, 0, 1e6);
  o.label_mesh_distance = m.number("label_mesh_distance", o.label_mesh_distance, 0, 10);
  auto r = root.section("render");
  o.render.width = r.integer("width", o.render.width, 16, 8192);
  o.render.height = r.integer("height", o.render.height, 16, 8192);
  o.render.cut = r.number("cut", o.render.cut, 0.05, 1.0);
  auto e = root.section("evaluate");
  o.evaluate.depth_tolerance = e.number("depth_tolerance", o.evaluate.depth_tolerance, 1e-4, 10);
  o.evaluate.distance_threshold =
      e.number("distance_threshold", o.evaluate.distance_threshold, 1e-4, 10);
  o.evaluate.sample_spacing = e.number("sample_spacing", o.evaluate.sample_spacing, 1e-3, 1);
  o.evaluate.scanned = e.boolean("scanned", o.evaluate.scanned);
  return o;
}

}  // namespace mvcnet::map
