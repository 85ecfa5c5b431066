# The pickbench command line: one file per command (see tools/README.md).
file(GLOB TOOLS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(pickbench ${TOOLS_SOURCES})
target_link_libraries(pickbench PRIVATE pickbench_sim pickbench_drivers pickbench_twin CLI11::CLI11 spdlog::spdlog)
pickbench_target_options(pickbench)
