# The clang fuzz build (-DPICKBENCH_FUZZ=ON, tools/fuzz): one libFuzzer executable for every
# target of fuzz_targets.h (chosen by PICKBENCH_FUZZ_TARGET), and one CTest test per target,
# label `fuzz`, that fuzzes it for PICKBENCH_FUZZ_SECONDS seconds from its kept cases.
set(PICKBENCH_FUZZ_SECONDS 25 CACHE STRING "seconds each fuzz target runs under ctest -L fuzz")
set(PICKBENCH_FUZZ_TARGETS scenario cell suite perception_suite camera_info records run_json model_files mesh
    rtde dashboard urscript)
add_executable(fuzz_pickbench ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_main.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_targets.cc ${CMAKE_CURRENT_SOURCE_DIR}/test_data.cc)
target_link_libraries(fuzz_pickbench PRIVATE pickbench_sim pickbench_drivers assimp::assimp)
target_compile_definitions(fuzz_pickbench PRIVATE PICKBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_options(fuzz_pickbench PRIVATE -fsanitize=fuzzer)
foreach(target ${PICKBENCH_FUZZ_TARGETS})
  add_test(NAME fuzz.${target}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz_target.sh $<TARGET_FILE:fuzz_pickbench> ${target}
            ${PICKBENCH_FUZZ_SECONDS} ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(fuzz.${target} PROPERTIES LABELS fuzz TIMEOUT 300)
endforeach()
