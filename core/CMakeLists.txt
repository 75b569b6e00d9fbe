# core/: fixed-allocation 2D local SLAM. Links solvers/ and Eigen, never hal/ or drivers/.
limo_library(NAME limo_core FOLDER core
  SOURCES
    check.cc
  PUBLIC_LIBS limo_solvers Eigen3::Eigen Boost::headers)
