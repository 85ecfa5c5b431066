# The loopback twin of the real cell's controllers, backed by the MuJoCo scene: needs both the
# simulator (sim/) and the drivers' emulators (drivers/).
file(GLOB TWIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(pickbench_twin ${TWIN_SOURCES})
target_link_libraries(pickbench_twin PUBLIC pickbench_sim pickbench_drivers PRIVATE yaml-cpp)
pickbench_target_options(pickbench_twin)
