# Robot-agnostic code: frame types, geometry, perception, kinematics, the pick cycle.
# No MuJoCo, OSMesa, assimp or sockets here.
file(GLOB PIPELINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/perception/*.cc)
add_library(pickbench_pipeline ${PIPELINE_SOURCES})
target_include_directories(pickbench_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pickbench_pipeline PUBLIC Eigen3::Eigen ${OpenCV_LIBS} pickbench_pcl yaml-cpp nlohmann_json::nlohmann_json
  PRIVATE Ceres::ceres)
target_include_directories(pickbench_pipeline SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
pickbench_target_options(pickbench_pipeline)
