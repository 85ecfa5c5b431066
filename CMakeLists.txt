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
# Scene checks of the pick cycle: OctoMap occupancy maps and FCL collision queries (as MoveIt).
find_package(octomap REQUIRED)
find_package(fcl 0.7 REQUIRED)
find_package(benchmark REQUIRED)
find_package(GTest REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)

# The libFuzzer build (tools/fuzz): clang with -fsanitize=fuzzer, every target of ours built
# with coverage instrumentation, AddressSanitizer and UndefinedBehaviorSanitizer; only the fuzz
# targets are defined in tests/ then (tests/fuzz/fuzz.cmake). Off when clang's libFuzzer is
# not there.
option(PICKBENCH_FUZZ "Build the libFuzzer targets (needs clang and libclang-rt; see tools/fuzz)" OFF)
if(PICKBENCH_FUZZ)
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS "-fsanitize=fuzzer")
  check_cxx_source_compiles("extern \"C\" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }"
    PICKBENCH_HAVE_LIBFUZZER)
  unset(CMAKE_REQUIRED_FLAGS)
  if(NOT PICKBENCH_HAVE_LIBFUZZER)
    message(WARNING "PICKBENCH_FUZZ: ${CMAKE_CXX_COMPILER} cannot link -fsanitize=fuzzer (use clang++ with "
                    "libclang-rt-14-dev); the fuzz targets are off")
    set(PICKBENCH_FUZZ OFF)
  else()
    add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                        -fno-omit-frame-pointer)
    add_link_options(-fsanitize=address,undefined)
  endif()
endif()

# Warnings are errors on our own targets only; third-party headers are SYSTEM. (Not in the
# clang fuzz build, whose warnings differ from the GCC build's.)
function(pickbench_target_options target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Werror -Wno-deprecated-declarations)
  if(PICKBENCH_FUZZ)
    target_compile_options(${target} PRIVATE -Wno-error)
  endif()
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
add_subdirectory(sim/twin)  # needs both sim and drivers
add_subdirectory(tools)

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
