# core/: fixed-allocation 2D local SLAM. Links solvers/ and Eigen, never hal/ or drivers/.
limo_library(NAME limo_core FOLDER core
  SOURCES
    check.cc
    probability_grid_2d.cc
    probability_values.cc
    range_data_inserter_2d.cc
    voxel_filter_2d.cc
    motion_filter_2d.cc
    scan_matcher_2d.cc
    internal/correlative_scan_matcher_2d.cc
    real_time_correlative_scan_matcher_2d.cc
    fast_correlative_scan_matcher_2d.cc
    pose_extrapolator_2d.cc
    submaps_2d.cc
    local_slam_2d.cc
    map_renderer_2d.cc
    map_verdict_2d.cc
  PUBLIC_LIBS limo_solvers limo_static_lm limo_ceres_scan_matcher Eigen3::Eigen Boost::headers)

limo_test(NAME probability_values_test SOURCES probability_values_test.cc
          LIBS limo_core BZip2::BZip2)
limo_test(NAME probability_grid_2d_test SOURCES probability_grid_2d_test.cc LIBS limo_core)
limo_test(NAME ray_to_pixel_mask_test SOURCES internal/ray_to_pixel_mask_test.cc LIBS limo_core)
# The shared-data skip that CI turns into a failure (LIMO_REQUIRE_SHARED_DATA).
limo_test(NAME shared_data_test_support_test SOURCES internal/shared_data_test_support_test.cc
          LIBS limo_core)
limo_test(NAME range_data_inserter_2d_test SOURCES range_data_inserter_2d_test.cc
          LIBS limo_core)
limo_test(NAME voxel_filter_2d_test SOURCES voxel_filter_2d_test.cc LIBS limo_core)
limo_test(NAME motion_filter_2d_test SOURCES motion_filter_2d_test.cc LIBS limo_core)
limo_test(NAME scan_matcher_2d_test SOURCES scan_matcher_2d_test.cc LIBS limo_core)
limo_test(NAME map_renderer_2d_test SOURCES map_renderer_2d_test.cc LIBS limo_core LABELS map)
limo_test(NAME map_verdict_2d_test SOURCES map_verdict_2d_test.cc LIBS limo_core LABELS map)
limo_test(NAME real_time_correlative_scan_matcher_2d_test
          SOURCES real_time_correlative_scan_matcher_2d_test.cc LIBS limo_core)
limo_benchmark(NAME grid_benchmark SOURCES grid_benchmark.cc LIBS limo_core)
limo_test(NAME fast_correlative_scan_matcher_2d_test
          SOURCES fast_correlative_scan_matcher_2d_test.cc LIBS limo_core)
limo_benchmark(NAME fast_correlative_scan_matcher_2d_benchmark
               SOURCES fast_correlative_scan_matcher_2d_benchmark.cc LIBS limo_core)
limo_test(NAME pose_extrapolator_2d_test SOURCES pose_extrapolator_2d_test.cc LIBS limo_core)
limo_test(NAME submaps_2d_test SOURCES submaps_2d_test.cc LIBS limo_core)
# Global SLAM: the pose graph behind local SLAM (its optimizer is solvers/pose_graph).
target_sources(limo_core PRIVATE pose_graph_2d.cc)
target_link_libraries(limo_core PUBLIC limo_pose_graph)
limo_test(NAME pose_graph_2d_test SOURCES pose_graph_2d_test.cc LIBS limo_core LABELS slam)
