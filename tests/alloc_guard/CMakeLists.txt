# The allocation guard (STYLE.md, "Proving no heap after start-up"). It replaces malloc and
# operator new for the whole executable, so it is linked only into test executables
# labelled `alloc`, and not built at all in sanitizer builds (which replace malloc).
if(NOT LIMO_SANITIZE)
  add_library(limo_alloc_guard STATIC alloc_guard.cc)
  target_include_directories(limo_alloc_guard PUBLIC "${PROJECT_SOURCE_DIR}")
  limo_test(NAME alloc_guard_test SOURCES alloc_guard_test.cc
            LIBS limo_alloc_guard limo_static_lm limo_test_workloads LABELS alloc)
  limo_test(NAME core_alloc_test SOURCES core_alloc_test.cc
            LIBS limo_alloc_guard limo_core LABELS alloc)
  limo_test(NAME local_slam_alloc_test
            SOURCES local_slam_alloc_test.cc ${PROJECT_SOURCE_DIR}/app/slam_config.cc
                    ${PROJECT_SOURCE_DIR}/app/toml_limits.cc
            LIBS limo_alloc_guard limo_app LABELS alloc slam)
  target_include_directories(local_slam_alloc_test PRIVATE "${PROJECT_SOURCE_DIR}/tests/slam")
  # The daemon's SLAM loop (app/slam_loop.h) on its own thread.
  limo_test(NAME daemon_alloc_test SOURCES daemon_alloc_test.cc
            LIBS limo_alloc_guard limo_daemon LABELS alloc daemon)
  target_include_directories(daemon_alloc_test PRIVATE "${PROJECT_SOURCE_DIR}/tests/slam")
endif()

# Eigen's runtime allocation check around a static LM solve, with assertions on.
limo_test(NAME eigen_no_malloc_test SOURCES eigen_no_malloc_test.cc
          LIBS limo_static_lm limo_test_workloads)
target_compile_definitions(eigen_no_malloc_test PRIVATE EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(eigen_no_malloc_test PRIVATE -UNDEBUG)
# tests/ may include anything; the room fixture is a header beside this file.
target_include_directories(eigen_no_malloc_test PRIVATE "${PROJECT_SOURCE_DIR}")
