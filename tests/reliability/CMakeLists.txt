# The adversarial suite (docs/reliability.md): the real limo-mapper binary attacked with
# hostile configs, recordings, files and clients. Each test file is one area of promises.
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
