# The adversarial suite (docs/reliability.md): the real limo-mapper binary attacked with
# hostile configs, recordings, files and clients. Each test file is one area of promises.

# Fault injection for the renames of a save (LD_PRELOAD; test only). Built without the
# sanitizers: it is preloaded into the binary under test.
if(LIMO_BUILD_TESTS)
  add_library(limo_fault_inject SHARED fault_inject.c)
  target_link_libraries(limo_fault_inject PRIVATE ${CMAKE_DL_LIBS})
  target_compile_options(limo_fault_inject PRIVATE -fno-sanitize=all)
  target_link_options(limo_fault_inject PRIVATE -fno-sanitize=all)
endif()

set(LIMO_RELIABILITY_TESTS config_attack_test recording_attack_test daemon_attack_test)
foreach(test ${LIMO_RELIABILITY_TESTS})
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${test}.cc")
    limo_test(NAME ${test} SOURCES ${test}.cc LIBS limo_control PNG::PNG LABELS reliability cli)
    if(TARGET ${test})
      target_compile_definitions(${test} PRIVATE LIMO_MAPPER_BIN="$<TARGET_FILE:limo-mapper>")
      target_include_directories(${test} PRIVATE "${PROJECT_SOURCE_DIR}")
      add_dependencies(${test} limo-mapper)
    endif()
  endif()
endforeach()

if(TARGET daemon_attack_test)
  target_sources(daemon_attack_test PRIVATE ${PROJECT_SOURCE_DIR}/app/map_files.cc
                                            ${PROJECT_SOURCE_DIR}/app/trajectory_file.cc)
  target_link_libraries(daemon_attack_test PRIVATE limo_daemon)
  target_compile_definitions(daemon_attack_test PRIVATE
                             LIMO_FAULT_INJECT_LIB="$<TARGET_FILE:limo_fault_inject>")
  add_dependencies(daemon_attack_test limo_fault_inject)
endif()
