# solvers/: the scan-matching problem and its solvers. Knows nothing of devices.
limo_library(NAME limo_solvers FOLDER solvers PUBLIC_LIBS Eigen3::Eigen)
add_subdirectory(ceres)
add_subdirectory(pose_graph)
add_subdirectory(static_lm)
