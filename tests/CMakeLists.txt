include(GoogleTest)

# The clang fuzz build (tools/fuzz) defines only the libFuzzer targets.
if(PICKBENCH_FUZZ)
  include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz.cmake)
  return()
endif()

# Unit tests of pipeline/ (tests/pipeline/<module>/ mirrors pipeline/<module>/): pure
# computation, seconds in all.
file(GLOB_RECURSE PIPELINE_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/*_test.cc)
add_executable(pipeline_tests ${PIPELINE_TESTS} test_data.cc)
target_link_libraries(pipeline_tests PRIVATE pickbench_pipeline GTest::gtest_main)
target_compile_definitions(pipeline_tests PRIVATE PICKBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
pickbench_target_options(pipeline_tests)
gtest_discover_tests(pipeline_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# Simulation tests: MuJoCo physics and OSMesa rendering, minutes in all.
file(GLOB SIM_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sim/*_test.cc)
add_executable(sim_tests ${SIM_TESTS} test_data.cc)
target_link_libraries(sim_tests PRIVATE pickbench_sim GTest::gtest_main)
target_compile_definitions(sim_tests PRIVATE PICKBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
pickbench_target_options(sim_tests)
gtest_discover_tests(sim_tests PROPERTIES LABELS sim DISCOVERY_TIMEOUT 60)

# Command-line tests: run the built pickbench binary.
file(GLOB TOOLS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tools/*_test.cc)
if(TOOLS_TESTS)
  add_executable(tools_tests ${TOOLS_TESTS} drivers/process_util.cc test_data.cc)
  target_link_libraries(tools_tests PRIVATE pickbench_sim GTest::gtest_main)
  target_compile_definitions(tools_tests PRIVATE PICKBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PICKBENCH_BINARY="$<TARGET_FILE:pickbench>")
  add_dependencies(tools_tests pickbench)
  pickbench_target_options(tools_tests)
  gtest_discover_tests(tools_tests PROPERTIES LABELS cli DISCOVERY_TIMEOUT 60)
endif()

# Benchmarks print figures; they are built but not part of the test suite.
file(GLOB BENCHMARKS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/benchmarks/*.cc)
if(BENCHMARKS)
  add_executable(pickbench_benchmarks ${BENCHMARKS} test_data.cc)
  target_link_libraries(pickbench_benchmarks PRIVATE pickbench_sim benchmark::benchmark)
  target_compile_definitions(pickbench_benchmarks PRIVATE PICKBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  pickbench_target_options(pickbench_benchmarks)
endif()

# Driver tests: protocol codecs, parsers and their fuzzing, cameras (label drivers), and the
# clients against the loopback emulators (suites named Twin*, labels drivers and twin).
file(GLOB DRIVERS_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/drivers/*_test.cc)
add_executable(drivers_tests ${DRIVERS_TESTS} drivers/process_util.cc test_data.cc)
target_link_libraries(drivers_tests PRIVATE pickbench_drivers GTest::gtest_main)
target_compile_definitions(drivers_tests PRIVATE PICKBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
pickbench_target_options(drivers_tests)
gtest_discover_tests(drivers_tests TEST_FILTER "-Twin*" PROPERTIES LABELS drivers DISCOVERY_TIMEOUT 60)
gtest_discover_tests(drivers_tests TEST_FILTER "Twin*" TEST_LIST drivers_twin_tests
  PROPERTIES LABELS twin DISCOVERY_TIMEOUT 60)
# A label list cannot pass through gtest_discover_tests' PROPERTIES: set both labels on the
# discovered twin tests in a script ctest includes after the discovered ones. The tests that
# follow the 125 Hz stream (TwinMotion, TwinLifecycle, TwinRtde) and the MuJoCo twin's tests
# share the lock `controller_timing`: ctest -j2 never runs two of them at once on a 2-core
# machine (other tests still run beside them).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/drivers_twin_labels.cmake
  "if(drivers_twin_tests)\n  set_tests_properties(\${drivers_twin_tests} PROPERTIES LABELS \"drivers;twin\")\n"
  "  foreach(t \${drivers_twin_tests})\n    if(t MATCHES \"^Twin(Motion|Lifecycle|Rtde)\\\\.\")\n"
  "      set_tests_properties(\${t} PROPERTIES RESOURCE_LOCK controller_timing)\n    endif()\n  endforeach()\n"
  "endif()\n")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_BINARY_DIR}/drivers_twin_labels.cmake)

# Figures for drivers/README.md (RTDE jitter, command-to-motion latency); not a test.
add_executable(drivers_figures ${CMAKE_CURRENT_SOURCE_DIR}/drivers/figures/drivers_figures.cc)
target_link_libraries(drivers_figures PRIVATE pickbench_drivers)
pickbench_target_options(drivers_figures)

# Figures for the README's reliability section (peak memory per object count); not a test.
add_executable(reliability_figures ${CMAKE_CURRENT_SOURCE_DIR}/figures/reliability_figures.cc)
target_link_libraries(reliability_figures PRIVATE pickbench_sim)
pickbench_target_options(reliability_figures)

# The kept fuzz cases (tests/data/fuzz/<target>/) replayed through the fuzz targets of
# tests/fuzz/ in this build: part of the unit tests. The fuzzing itself is tools/fuzz.
add_executable(fuzz_replay_tests fuzz/fuzz_replay_test.cc fuzz/fuzz_targets.cc test_data.cc)
target_link_libraries(fuzz_replay_tests PRIVATE pickbench_sim pickbench_drivers assimp::assimp GTest::gtest_main)
target_compile_definitions(fuzz_replay_tests PRIVATE PICKBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
pickbench_target_options(fuzz_replay_tests)
gtest_discover_tests(fuzz_replay_tests PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

# The real backend and the MuJoCo-backed twin (label twin): the backend against the twin in
# this process (free ports on 127.0.0.1), and `pickbench twin` + `pickbench pick --backend
# real` as processes stopped by their pid.
file(GLOB TWIN_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/twin/*_test.cc)
add_executable(twin_tests ${TWIN_TESTS} twin/background_process.cc drivers/process_util.cc test_data.cc)
target_link_libraries(twin_tests PRIVATE pickbench_twin GTest::gtest_main)
target_compile_definitions(twin_tests PRIVATE PICKBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PICKBENCH_BINARY="$<TARGET_FILE:pickbench>")
add_dependencies(twin_tests pickbench)
pickbench_target_options(twin_tests)
gtest_discover_tests(twin_tests PROPERTIES LABELS twin RESOURCE_LOCK controller_timing DISCOVERY_TIMEOUT 60)

# `pickbench slurm` on a real Slurm (label slurm): a single-node cluster on localhost (munged,
# slurmctld, slurmd as child processes, stopped by their pids) runs a campaign as a job array.
add_executable(slurm_tests slurm/slurm_test.cc drivers/process_util.cc test_data.cc)
target_link_libraries(slurm_tests PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
target_include_directories(slurm_tests PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(slurm_tests PRIVATE PICKBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PICKBENCH_BINARY="$<TARGET_FILE:pickbench>")
add_dependencies(slurm_tests pickbench)
pickbench_target_options(slurm_tests)
gtest_discover_tests(slurm_tests PROPERTIES LABELS slurm DISCOVERY_TIMEOUT 60)

# Figures for drivers/README.md measured through the MuJoCo twin; not a test.
add_executable(twin_figures ${CMAKE_CURRENT_SOURCE_DIR}/twin/figures/twin_figures.cc test_data.cc)
target_link_libraries(twin_figures PRIVATE pickbench_twin)
target_compile_definitions(twin_figures PRIVATE PICKBENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
pickbench_target_options(twin_figures)
