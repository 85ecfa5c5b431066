# MuJoCo backend: scenario loading, scene assembly, OSMesa rendering, depth noise, settling.
file(GLOB SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_library(pickbench_sim ${SIM_SOURCES})
# Convex hulls of the collision parts of mesh objects (Debian's libqhull-dev).
find_package(Qhull CONFIG REQUIRED)
target_link_libraries(pickbench_sim
  PUBLIC pickbench_pipeline mujoco::mujoco yaml-cpp nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::OSMESA assimp::assimp Qhull::qhull_r tinyxml2::tinyxml2 spdlog::spdlog)
pickbench_target_options(pickbench_sim)
