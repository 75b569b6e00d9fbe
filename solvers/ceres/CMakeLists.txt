# solvers/ceres/: the scan-matching problem through Ceres (Cartographer's reference backend)
# and through Ceres' TinySolver. The only target that links Ceres.
limo_library(NAME limo_ceres_scan_matcher FOLDER solvers/ceres
  SOURCES
    ceres_scan_matcher_2d.cc
    tiny_solver_scan_matcher_2d.cc
  PUBLIC_LIBS limo_solvers Eigen3::Eigen
  PRIVATE_LIBS Ceres::ceres)
# The internal functor headers include Ceres; their compile-alone check needs its headers
# (and the pose-graph types, which the folder's pose-graph headers use).
target_link_libraries(limo_ceres_scan_matcher_headers PRIVATE Ceres::ceres limo_pose_graph)

# The pose-graph reference (Cartographer's OptimizationProblem2D through Ceres).
limo_library(NAME limo_ceres_pose_graph FOLDER solvers/ceres
  SOURCES ceres_pose_graph_2d.cc
  PUBLIC_LIBS limo_pose_graph limo_solvers Eigen3::Eigen
  PRIVATE_LIBS Ceres::ceres)
target_link_libraries(limo_ceres_pose_graph_headers PRIVATE Ceres::ceres)

limo_test(NAME ceres_pose_graph_2d_test
  SOURCES ceres_pose_graph_2d_test.cc
  LIBS limo_ceres_pose_graph limo_pose_graph Ceres::ceres
  LABELS solvers)

limo_test(NAME ceres_scan_matcher_2d_test
  SOURCES ceres_scan_matcher_2d_test.cc
  LIBS limo_ceres_scan_matcher Ceres::ceres
  LABELS solvers)
