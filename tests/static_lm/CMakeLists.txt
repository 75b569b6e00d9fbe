# The static LM against Cartographer's recorded results (needs ../shared/data).
limo_test(NAME cartographer_workloads_static_lm_test
          SOURCES cartographer_workloads_static_lm_test.cc
          LIBS limo_core limo_static_lm limo_test_workloads)

# ns per solve on workloads A and B, and the chain-rule against the Jet evaluation.
limo_benchmark(NAME static_lm_benchmark SOURCES static_lm_benchmark.cc
               LIBS limo_static_lm limo_ceres_scan_matcher limo_test_workloads)
if(TARGET static_lm_benchmark)
  target_compile_definitions(static_lm_benchmark PRIVATE
                             LIMO_SHARED_DATA_DIR="${LIMO_SHARED_DATA_DIR}")
endif()
