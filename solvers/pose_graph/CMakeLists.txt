# solvers/pose_graph/: sparse pose adjustment, the 2D pose-graph optimiser (no Ceres).
limo_library(NAME limo_pose_graph FOLDER solvers/pose_graph
             SOURCES sparse_pose_adjustment_2d.cc
             PUBLIC_LIBS limo_solvers Eigen3::Eigen)

limo_test(NAME sparse_pose_adjustment_2d_test
          SOURCES sparse_pose_adjustment_2d_test.cc
          LIBS limo_pose_graph
          LABELS solvers)

limo_benchmark(NAME sparse_pose_adjustment_2d_benchmark
               SOURCES sparse_pose_adjustment_2d_benchmark.cc
               LIBS limo_pose_graph limo_ceres_pose_graph)
