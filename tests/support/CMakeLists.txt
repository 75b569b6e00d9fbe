# Test and benchmark support: loaders for the recorded workloads in ../shared/data.
limo_library(NAME limo_test_workloads FOLDER tests/support
             SOURCES cartographer_workload.cc
             PUBLIC_LIBS limo_solvers PRIVATE_LIBS BZip2::BZip2)
limo_test(NAME cartographer_workload_test SOURCES cartographer_workload_test.cc
          LIBS limo_core limo_test_workloads)
