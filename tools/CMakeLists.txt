# The pickbench command line.
add_executable(pickbench pickbench_main.cc perception_commands.cc planner_commands.cc)
target_link_libraries(pickbench PRIVATE pickbench_sim CLI11::CLI11 spdlog::spdlog)
pickbench_target_options(pickbench)
