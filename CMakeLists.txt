cmake_minimum_required(VERSION 3.25)
project(pickbench VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# All dependencies come from Debian 12 packages (see tools/setup).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs ml ximgproc)
find_package(Ceres 2.1 REQUIRED)
find_package(PCL 1.12 REQUIRED COMPONENTS common io features search kdtree segmentation)
find_package(mujoco 2.2.2 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(assimp REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(benchmark REQUIRED)
find_package(GTest REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)

# Warnings are errors on our own targets only; third-party headers are SYSTEM.
function(pickbench_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror -Wno-deprecated-declarations)
endfunction()

# PCL's imported include directories are plain variables; mark them SYSTEM.
add_library(pickbench_pcl INTERFACE)
target_include_directories(pickbench_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_link_libraries(pickbench_pcl INTERFACE ${PCL_LIBRARIES})
target_compile_definitions(pickbench_pcl INTERFACE ${PCL_DEFINITIONS})

# Where the shipped models and scenarios live, for the tools and tests.
set(PICKBENCH_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")

add_subdirectory(pipeline)
add_subdirectory(sim)
add_subdirectory(drivers)
add_subdirectory(tools)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
