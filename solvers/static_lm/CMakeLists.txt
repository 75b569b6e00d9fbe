# solvers/static_lm/: the static-memory Levenberg-Marquardt scan matcher (no Ceres).
limo_library(NAME limo_static_lm FOLDER solvers/static_lm
             SOURCES edge_occupied_space_2d.cc static_lm_scan_matcher_2d.cc
             PUBLIC_LIBS limo_solvers Eigen3::Eigen)
# Its 4-lane vector types never cross a non-inlined call: GCC's ABI note does not apply.
set_source_files_properties(edge_occupied_space_2d.cc PROPERTIES COMPILE_OPTIONS -Wno-psabi)

limo_test(NAME static_lm_test
          SOURCES jet3_test.cc edges_2d_test.cc levenberg_marquardt_test.cc
                  static_lm_scan_matcher_2d_test.cc
          LIBS limo_static_lm)
