# The real backend's protocol layer (UR RTDE / dashboard / URScript, RG2 Modbus TCP, Kinect
# and frame-folder cameras) and the loopback emulators of those controllers. Sockets,
# libmodbus and libfreenect stay in this library's .cc files.
find_package(Threads REQUIRED)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
pkg_check_modules(FREENECT REQUIRED IMPORTED_TARGET libfreenect)
pkg_get_variable(FREENECT_LIBDIR libfreenect libdir)
set(PICKBENCH_FAKENECT_DIR "${FREENECT_LIBDIR}/fakenect")
if(NOT EXISTS "${PICKBENCH_FAKENECT_DIR}")
  message(WARNING "libfreenect's fakenect library folder ${PICKBENCH_FAKENECT_DIR} is missing: "
                  "recordings cannot be played (Debian libfreenect-dev installs it)")
endif()

file(GLOB DRIVERS_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/net/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/ur/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/rg2/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/camera/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/emulators/*.cc
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)  # the real backend and the twin's control client
add_library(pickbench_drivers ${DRIVERS_SOURCES})
target_include_directories(pickbench_drivers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pickbench_drivers PUBLIC pickbench_pipeline Threads::Threads
  PRIVATE PkgConfig::MODBUS PkgConfig::FREENECT ${CMAKE_DL_LIBS})
target_compile_definitions(pickbench_drivers PRIVATE
  PICKBENCH_FAKENECT_DIR="${PICKBENCH_FAKENECT_DIR}")
pickbench_target_options(pickbench_drivers)
