// A house-sized semantic map (issue 31, "Scale"): N synthetic rooms (generate_scene of N
// distinct seeds) side by side on a grid in one world frame, a keyframe every 4th frame of
// each room's 30 fps walk, 320x240 with the sensor's noise, true poses, 13-class
// probabilities from the true labels (0.9 on the true class). The frames are rendered room
// by room, one keyframe at a time, and dropped once integrated, so the benchmark itself
// holds one frame. Measured: integration time per keyframe over the first and the last 10%
// of keyframes and per room, the map's bytes (statistics()) and the process's peak RSS
// (VmHWM) after each room, bytes per m^2 of room surface, the final mesh extraction.
// Only SemanticVolume's public API is used.
// Usage: mvcnet_bench_map_house [--rooms N] [--keyframes-per-room N] [--threads N]
//                               [--reverse] [--max-rss-gb X] [--json FILE]
// --reverse integrates the same rooms, at the same places, last room first: a room's time
// then shows what is the room's own cost and what the map's size adds.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <numeric>
#include <string>
#include <vector>

#include "mvcnet/data/synth/dataset_writer.h"
#include "mvcnet/data/synth/ray_caster.h"
#include "mvcnet/data/synth/renderer.h"
#include "mvcnet/data/synth/scene.h"
#include "mvcnet/data/synth/trajectory.h"
#include "mvcnet/map/semantic_volume.h"

namespace {
using namespace mvcnet;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return 1e3 * std::chrono::duration<double>(Clock::now() - t0).count();
}

// A field of /proc/self/status (VmHWM, VmRSS) or /proc/meminfo (MemAvailable), bytes.
int64_t proc_kb_field(const char* file, const char* key) {
  std::ifstream f(file);
  std::string line;
  const size_t n = std::strlen(key);
  while (std::getline(f, line))
    if (line.compare(0, n, key) == 0 && line.size() > n && line[n] == ':')
      return 1024 * std::atoll(line.c_str() + n + 1);
  return -1;
}
int64_t vm_hwm() { return proc_kb_field("/proc/self/status", "VmHWM"); }
int64_t vm_rss() { return proc_kb_field("/proc/self/status", "VmRSS"); }

// The 1-minute load average: the machine is shared, so the run records how busy it was.
double load_average() {
  std::ifstream f("/proc/loadavg");
  double l = -1;
  f >> l;
  return l;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double mean(const std::vector<double>& v) {
  return v.empty() ? 0 : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}

// The room's extent in its own frame: its inner box [0, room_size] and every box in it
// (windows and pictures sit on the walls), rotated by their yaw.
void scene_bounds(const data::synth::Scene& s, Eigen::Vector3d& lo, Eigen::Vector3d& hi) {
  lo = Eigen::Vector3d::Zero();
  hi = s.room_size;
  for (const auto& b : s.boxes) {
    const double c = std::abs(std::cos(b.yaw)), sn = std::abs(std::sin(b.yaw));
    const Eigen::Vector3d ext(c * b.half.x() + sn * b.half.y(), sn * b.half.x() + c * b.half.y(),
                              b.half.z());
    lo = lo.cwiseMin(b.centre - ext);
    hi = hi.cwiseMax(b.centre + ext);
  }
}

struct RoomRecord {
  int room = 0;
  uint64_t seed = 0;
  Eigen::Vector3d size, offset;
  double shell_m2 = 0;  // floor, ceiling and four walls
  std::vector<double> ms;
  double render_ms = 0;
  map::VolumeStatistics stats;
  int64_t rss = 0, hwm = 0;
};

int64_t map_bytes(const map::VolumeStatistics& s) { return s.tsdf_bytes + s.label_bytes; }

}  // namespace

int main(int argc, char** argv) {
  int rooms = 24, per_room = 16, threads = 2;
  double max_rss_gb = 0;
  bool reverse = false;
  std::string json;
  for (int i = 1; i < argc; ++i) {
    const bool has = i + 1 < argc;
    if (!std::strcmp(argv[i], "--rooms") && has) {
      rooms = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--keyframes-per-room") && has) {
      per_room = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--threads") && has) {
      threads = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--reverse")) {
      reverse = true;
    } else if (!std::strcmp(argv[i], "--max-rss-gb") && has) {
      max_rss_gb = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--json") && has) {
      json = argv[++i];
    } else {
      std::fprintf(stderr,
                   "usage: mvcnet_bench_map_house [--rooms N] [--keyframes-per-room N] "
                   "[--threads N] [--reverse] [--max-rss-gb X] [--json FILE]\n");
      return 2;
    }
  }
  if (rooms < 1 || per_room < 1 || threads < 1 || max_rss_gb < 0) {
    std::fprintf(stderr,
                 "mvcnet_bench_map_house: --rooms, --keyframes-per-room and --threads must be "
                 "positive\n");
    return 2;
  }
  // A guard for a shared machine: the run stops before a room once the process's RSS has
  // passed this (default: 60% of MemAvailable at the start), and says so.
  const int64_t rss_limit =
      max_rss_gb > 0 ? int64_t(max_rss_gb * 1e9)
                     : int64_t(0.6 * double(proc_kb_field("/proc/meminfo", "MemAvailable")));
  omp_set_num_threads(threads);
  const int W = 320, H = 240, K = 13;
  const auto camera = data::synth::synthetic_camera(W, H);
  const map::VolumeOptions o;  // configs/map.yaml's defaults

  // The grid: every room in a cell larger than the largest room by 1 m on each axis, so no
  // room's surfaces (nor their truncation bands, TSDF units or label blocks) meet another's.
  std::vector<uint64_t> seeds;
  std::vector<Eigen::Vector3d> los;
  Eigen::Vector2d cell(0, 0);
  for (int r = 0; r < rooms; ++r) {
    seeds.push_back(uint64_t(100 + r));
    Eigen::Vector3d lo, hi;
    scene_bounds(data::synth::generate_scene(seeds.back()), lo, hi);
    los.push_back(lo);
    cell = cell.cwiseMax((hi - lo).head<2>());
  }
  cell.array() += 1.0;
  const int columns = int(std::ceil(std::sqrt(double(rooms))));
  const int grid_rows = (rooms + columns - 1) / columns;

  std::printf(
      "house: %d rooms on a %dx%d grid (cells %.2f x %.2f m), %d keyframes per room (every 4th "
      "frame at 30 fps), %dx%d, voxel %.3f m, truncation %.3f m, %d threads, RSS guard %.1f GB%s\n",
      rooms, columns, grid_rows, cell.x(), cell.y(), per_room, W, H, o.voxel_size, o.truncation,
      threads, rss_limit / 1e9, reverse ? ", rooms in reverse order" : "");
  std::fflush(stdout);

  std::vector<float> probabilities(size_t(K) * W * H);
  auto fill_probabilities = [&](const cv::Mat& labels) {
    std::fill(probabilities.begin(), probabilities.end(), 0.1f / (K - 1));
    for (int p = 0; p < W * H; ++p)
      if (labels.data[p] >= 1) probabilities[size_t((labels.data[p] - 1) * W * H + p)] = 0.9f;
  };
  // Untimed warm-up: two keyframes of a room outside the house (seed 99) into a throwaway
  // volume, so the first timed keyframe does not pay the process's one-time start (OpenMP's
  // threads, the first heap growth; measured 1.8 s for the first keyframe without it).
  std::vector<double> warmup_ms;
  {
    const auto scene = data::synth::generate_scene(99);
    const data::synth::RayCaster caster(scene);
    const auto poses = data::synth::make_trajectory(scene, 8, 30, 99);
    map::SemanticVolume warm(o, K);
    for (int i = 0; i < 2; ++i) {
      const auto f =
          data::synth::render(scene, caster, poses[size_t(4 * i)], camera, {}, 99000 + uint64_t(i));
      fill_probabilities(f.labels);
      const auto t0 = Clock::now();
      warm.integrate({f.depth, camera, poses[size_t(4 * i)], probabilities.data(), H, W},
                     "warm-up");
      warmup_ms.push_back(ms_since(t0));
    }
  }
  std::printf("warm-up (untimed, seed 99, thrown away): %.0f, %.0f ms\n", warmup_ms[0],
              warmup_ms[1]);

  const int64_t rss_start = vm_rss();
  const double load_start = load_average();
  const auto t_run = Clock::now();
  map::SemanticVolume volume(o, K);
  std::vector<RoomRecord> records;
  std::vector<double> all_ms;
  bool stopped = false;
  std::printf("%4s %5s %-16s %8s %8s %9s %9s %9s %9s %9s %10s %10s\n", "room", "seed", "size m",
              "ms/kf", "ms/kf", "map MB", "TSDF MB", "label MB", "RSS MB", "HWM MB", "MB/m2",
              "room MB/m2");
  std::printf("%4s %5s %-16s %8s %8s %9s %9s %9s %9s %9s %10s %10s\n", "", "", "", "median", "mean",
              "", "", "", "", "", "(so far)", "(added)");
  for (int step = 0; step < rooms; ++step) {
    const int r = reverse ? rooms - 1 - step : step;
    if (vm_rss() > rss_limit) {
      std::printf("stopped before room %d (step %d): RSS %.2f GB above the guard %.2f GB\n", r,
                  step, vm_rss() / 1e9, rss_limit / 1e9);
      stopped = true;
      break;
    }
    RoomRecord rec;
    rec.room = r;
    rec.seed = seeds[size_t(r)];
    const auto scene = data::synth::generate_scene(rec.seed);
    const data::synth::RayCaster caster(scene);
    rec.size = scene.room_size;
    const double X = rec.size.x(), Y = rec.size.y(), Z = rec.size.z();
    rec.shell_m2 = 2 * X * Y + 2 * Z * (X + Y);
    const int col = r % columns, row = r / columns;
    rec.offset = Eigen::Vector3d(col * cell.x(), row * cell.y(), 0) - los[size_t(r)];
    rec.offset.z() = 0;
    const Eigen::Isometry3d T_world_room(Eigen::Translation3d(rec.offset));
    const auto poses = data::synth::make_trajectory(scene, 4 * per_room, 30, rec.seed);
    for (int i = 0; i < per_room; ++i) {
      const auto& T_room_cam = poses[size_t(4 * i)];
      const auto t_render = Clock::now();
      const auto f =
          data::synth::render(scene, caster, T_room_cam, camera, {}, rec.seed * 1000 + uint64_t(i));
      fill_probabilities(f.labels);
      rec.render_ms += ms_since(t_render);
      map::MapView view{f.depth, camera, T_world_room * T_room_cam, probabilities.data(), H, W};
      const std::string where = "room " + std::to_string(r) + " keyframe " + std::to_string(i);
      // The renderer's first at::parallel_for sets OpenMP's threads to LibTorch's default:
      // the map's integration gets the threads asked for.
      omp_set_num_threads(threads);
      const auto t0 = Clock::now();
      volume.integrate(view, where);
      rec.ms.push_back(ms_since(t0));
      all_ms.push_back(rec.ms.back());
    }
    rec.stats = volume.statistics();
    rec.rss = vm_rss();
    rec.hwm = vm_hwm();
    records.push_back(rec);
    double shell = 0;
    for (const auto& q : records) shell += q.shell_m2;
    const int64_t added = map_bytes(rec.stats) -
                          (records.size() > 1 ? map_bytes(records[records.size() - 2].stats) : 0);
    char size[32];
    std::snprintf(size, sizeof size, "%.1fx%.1fx%.1f", X, Y, Z);
    std::printf("%4d %5llu %-16s %8.1f %8.1f %9.1f %9.1f %9.1f %9.1f %9.1f %10.3f %10.3f\n", r,
                (unsigned long long)rec.seed, size, median(rec.ms), mean(rec.ms),
                map_bytes(rec.stats) / 1e6, rec.stats.tsdf_bytes / 1e6, rec.stats.label_bytes / 1e6,
                rec.rss / 1e6, rec.hwm / 1e6, map_bytes(rec.stats) / 1e6 / shell,
                added / 1e6 / rec.shell_m2);
    std::fflush(stdout);
  }
  const double run_s = ms_since(t_run) / 1e3;
  const double load_end = load_average();
  if (records.empty()) {
    std::fprintf(stderr, "mvcnet_bench_map_house: no room integrated (the RSS guard)\n");
    return 1;
  }
  const int n = int(all_ms.size());
  const int tenth = std::max(1, n / 10);
  const std::vector<double> first(all_ms.begin(), all_ms.begin() + tenth);
  const std::vector<double> last(all_ms.end() - tenth, all_ms.end());

  const auto t_extract = Clock::now();
  const auto mesh = volume.extract_mesh();
  const double extract_ms = ms_since(t_extract);
  const int64_t vertices = int64_t(mesh.positions.size());
  const auto final_stats = volume.statistics();
  const int64_t hwm_end = vm_hwm();
  // The extracted surface of each room: its triangles' areas, each triangle in the room of
  // the grid cell holding its centroid.
  std::vector<double> mesh_m2(size_t(rooms), 0.0);  // by room (grid cell), not by step
  double mesh_total_m2 = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.positions[size_t(t[0])].cast<double>();
    const Eigen::Vector3d b = mesh.positions[size_t(t[1])].cast<double>();
    const Eigen::Vector3d c = mesh.positions[size_t(t[2])].cast<double>();
    const double area = 0.5 * (b - a).cross(c - a).norm();
    const Eigen::Vector3d centroid = (a + b + c) / 3;
    const int col = int(std::floor(centroid.x() / cell.x()));
    const int row = int(std::floor(centroid.y() / cell.y()));
    const int room = row * columns + col;
    mesh_total_m2 += area;
    if (col >= 0 && col < columns && row >= 0 && room < rooms) mesh_m2[size_t(room)] += area;
  }

  double shell = 0, render_ms = 0;
  for (const auto& q : records) shell += q.shell_m2, render_ms += q.render_ms;
  std::vector<double> added_per_m2;  // each room's added bytes over its own surface
  for (size_t i = 0; i < records.size(); ++i)
    added_per_m2.push_back(
        double(map_bytes(records[i].stats) - (i ? map_bytes(records[i - 1].stats) : 0)) /
        records[i].shell_m2);
  // The least-squares line bytes = a + b * rooms over the rooms' series, and its R^2.
  double slope = 0, intercept = 0, r2 = 1;
  if (records.size() >= 2) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double m = double(records.size());
    for (size_t i = 0; i < records.size(); ++i) {  // x: the rooms integrated so far
      const double x = double(i + 1), y = double(map_bytes(records[i].stats));
      sx += x, sy += y, sxx += x * x, sxy += x * y;
    }
    slope = (m * sxy - sx * sy) / (m * sxx - sx * sx);
    intercept = (sy - slope * sx) / m;
    double ss_res = 0, ss_tot = 0;
    for (size_t i = 0; i < records.size(); ++i) {
      const double y = double(map_bytes(records[i].stats));
      const double e = y - (intercept + slope * double(i + 1));
      ss_res += e * e, ss_tot += (y - sy / m) * (y - sy / m);
    }
    r2 = ss_tot > 0 ? 1 - ss_res / ss_tot : 1;
  }
  const double growth = median(first) > 0 ? median(last) / median(first) : 0;
  // The trend of every keyframe's time against its index, Theil-Sen (the median of the
  // slopes between all pairs of keyframes: a few keyframes slowed by the shared machine do
  // not move it), in ms per 100 keyframes; 0: no growth with the map.
  double trend = 0;
  if (n >= 2) {
    std::vector<double> slopes;
    slopes.reserve(size_t(n) * size_t(n - 1) / 2);
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j)
        slopes.push_back((all_ms[size_t(j)] - all_ms[size_t(i)]) / (j - i));
    trend = 100 * median(slopes);
  }

  std::printf(
      "\n%d rooms, %d keyframes integrated in %.1f s (rendering %.1f s of it)%s; load "
      "average %.2f at the start, %.2f at the end\n",
      int(records.size()), n, run_s, render_ms / 1e3, stopped ? " (stopped early)" : "", load_start,
      load_end);
  std::printf(
      "integration ms/keyframe, first %d: median %.1f, mean %.1f; last %d: median %.1f, "
      "mean %.1f; last/first medians %.2fx\n",
      tenth, median(first), mean(first), tenth, median(last), mean(last), growth);
  std::printf(
      "trend of all %d keyframes' times (Theil-Sen): %+.2f ms per 100 keyframes (median "
      "%.1f ms)\n",
      n, trend, median(all_ms));
  std::printf(
      "map: %.1f MB (TSDF %.1f, labels %.1f), %lld TSDF units, %lld TSDF voxels, %lld "
      "label blocks, %lld observed voxels, %.1f m3 of label blocks\n",
      map_bytes(final_stats) / 1e6, final_stats.tsdf_bytes / 1e6, final_stats.label_bytes / 1e6,
      (long long)final_stats.tsdf_units, (long long)final_stats.tsdf_voxels,
      (long long)final_stats.label_blocks, (long long)final_stats.label_voxels,
      final_stats.allocated_m3);
  std::printf(
      "bytes per m2 of room surface (floor, ceiling, walls; %.0f m2): %.3f MB; each "
      "room's own: %.3f-%.3f MB (median %.3f)\n",
      shell, map_bytes(final_stats) / 1e6 / shell,
      added_per_m2.empty() ? 0 : *std::min_element(added_per_m2.begin(), added_per_m2.end()) / 1e6,
      added_per_m2.empty() ? 0 : *std::max_element(added_per_m2.begin(), added_per_m2.end()) / 1e6,
      median(added_per_m2) / 1e6);
  std::vector<double> added_per_mesh_m2;
  for (size_t i = 0; i < records.size(); ++i)
    if (mesh_m2[size_t(records[i].room)] > 0)
      added_per_mesh_m2.push_back(added_per_m2[i] * records[i].shell_m2 /
                                  mesh_m2[size_t(records[i].room)]);
  std::printf(
      "bytes per m2 of extracted surface (%.0f m2 of triangles): %.3f MB; each room's "
      "added bytes over its own triangles: %.3f-%.3f MB (median %.3f)\n",
      mesh_total_m2, mesh_total_m2 > 0 ? map_bytes(final_stats) / 1e6 / mesh_total_m2 : 0.0,
      added_per_mesh_m2.empty()
          ? 0
          : *std::min_element(added_per_mesh_m2.begin(), added_per_mesh_m2.end()) / 1e6,
      added_per_mesh_m2.empty()
          ? 0
          : *std::max_element(added_per_mesh_m2.begin(), added_per_mesh_m2.end()) / 1e6,
      median(added_per_mesh_m2) / 1e6);
  std::printf("map bytes against rooms: %.1f MB per room + %.1f MB, R^2 %.4f\n", slope / 1e6,
              intercept / 1e6, r2);
  std::printf("mesh extraction: %.0f ms, %lld vertices\n", extract_ms, (long long)vertices);
  std::printf(
      "peak RSS (VmHWM): %.1f MB after the last room, %.1f MB after extraction (RSS "
      "before the map: %.1f MB)\n",
      records.empty() ? 0 : records.back().hwm / 1e6, hwm_end / 1e6, rss_start / 1e6);

  if (!json.empty()) {
    std::ofstream f(json);
    f << "{\"rooms\": " << records.size() << ", \"rooms_requested\": " << rooms
      << ", \"stopped_early\": " << (stopped ? "true" : "false")
      << ", \"reverse\": " << (reverse ? "true" : "false")
      << ", \"keyframes_per_room\": " << per_room << ", \"keyframes\": " << n
      << ", \"width\": " << W << ", \"height\": " << H << ", \"threads\": " << threads
      << ", \"voxel_size\": " << o.voxel_size << ", \"truncation\": " << o.truncation
      << ", \"grid\": [" << columns << ", " << grid_rows << "], \"cell_m\": [" << cell.x() << ", "
      << cell.y() << "], \"run_s\": " << run_s << ", \"render_s\": " << render_ms / 1e3
      << ", \"first_tenth\": {\"keyframes\": " << tenth << ", \"median_ms\": " << median(first)
      << ", \"mean_ms\": " << mean(first) << "}, \"last_tenth\": {\"keyframes\": " << tenth
      << ", \"median_ms\": " << median(last) << ", \"mean_ms\": " << mean(last)
      << "}, \"last_over_first_median\": " << growth
      << ", \"trend_ms_per_100_keyframes\": " << trend << ", \"median_ms\": " << median(all_ms)
      << ", \"mean_ms\": " << mean(all_ms) << ", \"extract_ms\": " << extract_ms
      << ", \"vertices\": " << vertices << ", \"tsdf_units\": " << final_stats.tsdf_units
      << ", \"tsdf_voxels\": " << final_stats.tsdf_voxels
      << ", \"label_blocks\": " << final_stats.label_blocks
      << ", \"label_voxels\": " << final_stats.label_voxels
      << ", \"tsdf_bytes\": " << final_stats.tsdf_bytes
      << ", \"label_bytes\": " << final_stats.label_bytes
      << ", \"bytes\": " << map_bytes(final_stats)
      << ", \"allocated_m3\": " << final_stats.allocated_m3
      << ", \"mesh_surface_m2\": " << mesh_total_m2 << ", \"surface_m2\": " << shell
      << ", \"bytes_per_surface_m2\": " << map_bytes(final_stats) / shell
      << ", \"bytes_per_room_fit\": " << slope << ", \"bytes_fit_intercept\": " << intercept
      << ", \"bytes_fit_r2\": " << r2 << ", \"warmup_ms\": [" << warmup_ms[0] << ", "
      << warmup_ms[1] << "]"
      << ", \"load_average\": [" << load_start << ", " << load_end << "]"
      << ", \"rss_before_map\": " << rss_start << ", \"vm_hwm_after_extraction\": " << hwm_end
      << ", \"per_room\": [";
    for (size_t i = 0; i < records.size(); ++i) {
      const auto& q = records[i];
      f << (i ? ", " : "") << "{\"room\": " << q.room << ", \"seed\": " << q.seed
        << ", \"size_m\": [" << q.size.x() << ", " << q.size.y() << ", " << q.size.z()
        << "], \"offset_m\": [" << q.offset.x() << ", " << q.offset.y() << ", " << q.offset.z()
        << "], \"surface_m2\": " << q.shell_m2
        << ", \"mesh_surface_m2\": " << mesh_m2[size_t(q.room)]
        << ", \"median_ms\": " << median(q.ms) << ", \"mean_ms\": " << mean(q.ms)
        << ", \"render_ms\": " << q.render_ms << ", \"bytes\": " << map_bytes(q.stats)
        << ", \"tsdf_bytes\": " << q.stats.tsdf_bytes
        << ", \"label_bytes\": " << q.stats.label_bytes
        << ", \"tsdf_units\": " << q.stats.tsdf_units
        << ", \"label_blocks\": " << q.stats.label_blocks
        << ", \"label_voxels\": " << q.stats.label_voxels << ", \"vm_rss\": " << q.rss
        << ", \"vm_hwm\": " << q.hwm << ", \"added_bytes_per_surface_m2\": " << added_per_m2[i]
        << ", \"ms\": [";
      for (size_t k = 0; k < q.ms.size(); ++k) f << (k ? ", " : "") << q.ms[k];
      f << "]}";
    }
    f << "]}\n";
  }
  return 0;
}
