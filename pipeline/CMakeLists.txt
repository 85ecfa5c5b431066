# Robot-agnostic code, one library per module (see pipeline/README.md). Dependencies point
# one way: core <- robot <- perception <- pick <- campaign, and results <- campaign. No
# MuJoCo, OSMesa, assimp or sockets anywhere in pipeline/.
function(pickbench_module name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cc)
  add_library(pickbench_${name} ${sources})
  target_include_directories(pickbench_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(pickbench_${name} PUBLIC ${ARG_DEPS})
  pickbench_target_options(pickbench_${name})
endfunction()

pickbench_module(core DEPS Eigen3::Eigen ${OpenCV_LIBS} pickbench_pcl yaml-cpp nlohmann_json::nlohmann_json)
target_include_directories(pickbench_core SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
# Where the shipped models, cells and scenarios of this source tree live.
target_compile_definitions(pickbench_core PUBLIC PICKBENCH_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
pickbench_module(robot DEPS pickbench_core)
pickbench_module(perception DEPS pickbench_robot pickbench_pcl)
# The seed planners' fits (quadric_handles' nothing, +refine's primitives) use Ceres; only here.
target_link_libraries(pickbench_perception PRIVATE Ceres::ceres)
pickbench_module(pick DEPS pickbench_perception fcl ${OCTOMAP_LIBRARIES})
target_include_directories(pickbench_pick SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
pickbench_module(results DEPS pickbench_core)
# three.js for the 3D views (tools/setup installs it there with npm; not in the repository).
target_compile_definitions(pickbench_results PRIVATE PICKBENCH_SOURCE_WEB_DIR="${PROJECT_SOURCE_DIR}/build/web"
  PICKBENCH_BINARY_WEB_DIR="${PROJECT_BINARY_DIR}/web")
pickbench_module(campaign DEPS pickbench_pick pickbench_results)
pickbench_module(validation DEPS pickbench_campaign Ceres::ceres)

# The build's version in the trial records: the project version and, in a git checkout,
# `git describe` at configure time.
execute_process(COMMAND git describe --always --dirty
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE PICKBENCH_GIT_DESCRIBE
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/campaign/records.cc PROPERTIES COMPILE_DEFINITIONS
  "PICKBENCH_VERSION=\"${PROJECT_VERSION}\";PICKBENCH_GIT_DESCRIBE=\"${PICKBENCH_GIT_DESCRIBE}\"")

# Everything of pipeline/ in one name, for backends and tools.
add_library(pickbench_pipeline INTERFACE)
target_link_libraries(pickbench_pipeline INTERFACE pickbench_campaign pickbench_validation)
