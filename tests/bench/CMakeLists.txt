# Benchmarks: built with the project (not by scripts/test.sh, which sets MVCNET_BUILD_BENCH=OFF),
# built and run by scripts/bench.sh (never by ctest).
add_executable(mvcnet_bench_ops bench_ops.cpp)
target_link_libraries(mvcnet_bench_ops PRIVATE mvcnet_ops_registered mvcnet_warnings)
target_compile_options(mvcnet_bench_ops PRIVATE -O2)

add_executable(mvcnet_bench_train bench_train.cpp)
target_link_libraries(mvcnet_bench_train PRIVATE mvcnet_model mvcnet_warnings)

add_executable(mvcnet_bench_data bench_data.cpp)
target_link_libraries(mvcnet_bench_data PRIVATE mvcnet_data mvcnet_warnings)

# The odometry peers (OpenCV contrib's rgbd module) are linked into this benchmark only.
find_package(OpenCV REQUIRED COMPONENTS rgbd)
add_executable(mvcnet_bench_odometry bench_odometry.cpp)
target_link_libraries(mvcnet_bench_odometry PRIVATE mvcnet_pose opencv_rgbd mvcnet_warnings)
# Open3D's RGB-D odometry joins the peers where libopen3d-dev is installed (scripts/setup.sh
# installs it); without it the benchmark runs the other peers and says so.
find_package(Open3D QUIET)
if(Open3D_FOUND)
  target_link_libraries(mvcnet_bench_odometry PRIVATE Open3D::Open3D)
  target_compile_definitions(mvcnet_bench_odometry PRIVATE MVCNET_BENCH_OPEN3D)
else()
  message(STATUS "Open3D not found: mvcnet_bench_odometry runs without its Open3D peer")
endif()

add_executable(mvcnet_bench_fuse bench_fuse.cpp)
target_link_libraries(mvcnet_bench_fuse PRIVATE mvcnet_fusion mvcnet_warnings)

# mvcnet-map's integration against Open3D's own colour TSDF integrations.
add_executable(mvcnet_bench_map bench_map.cpp)
target_link_libraries(mvcnet_bench_map PRIVATE mvcnet_map Open3D::Open3D mvcnet_warnings)

# A house of synthetic rooms in one map (issue 31, scale): time per keyframe at the start and
# the end, the map's bytes and peak RSS after each room; SemanticVolume's public API only.
add_executable(mvcnet_bench_map_house bench_map_house.cpp)
target_link_libraries(mvcnet_bench_map_house PRIVATE mvcnet_map mvcnet_data OpenMP::OpenMP_CXX
                      mvcnet_warnings)

# Float32 drift of 2 processes against 1 and of 2 threads against 1 (docs/distributed.md,
# processes): runs mvcnet-train, compares the checkpoints; measured, not asserted.
add_executable(mvcnet_bench_dist_drift bench_dist_drift.cpp)
target_link_libraries(mvcnet_bench_dist_drift PRIVATE mvcnet_model mvcnet_warnings)
target_compile_definitions(mvcnet_bench_dist_drift PRIVATE MVCNET_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(mvcnet_bench_dist_drift mvcnet-train)

# mvcnet-live's benchmark (scripts/bench_live.sh): an untrained full-width export for the
# 320x240 timing.
find_package(CLI11 CONFIG REQUIRED)
add_executable(mvcnet_bench_live_model bench_live_model.cpp)
target_link_libraries(mvcnet_bench_live_model PRIVATE mvcnet_model CLI11::CLI11 mvcnet_warnings)
