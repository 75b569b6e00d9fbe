# The static LM against Cartographer's recorded results (needs ../shared/data).
limo_test(NAME cartographer_workloads_static_lm_test
          SOURCES cartographer_workloads_static_lm_test.cc
          LIBS limo_static_lm limo_test_workloads)
