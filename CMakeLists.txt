cmake_minimum_required(VERSION 3.22)
project(tribo VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
add_compile_options(-Wall -Wextra -Wpedantic)
# The fuzz tree (scripts/fuzz): clang, the pure libraries instrumented for libFuzzer and the sanitizers, and only
# the fuzz targets (fuzz/).
option(TRIBO_FUZZ "build the libFuzzer targets only (clang)" OFF)
if(TRIBO_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(spdlog REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)  # sd_notify: readiness and watchdog under systemd

# --- topic types: generated from the IDL at build time, never committed ---------------------------------------
set(TRIBO_GEN_DIR ${CMAKE_BINARY_DIR}/gen)
set(TRIBO_IDL ${CMAKE_SOURCE_DIR}/idl/tribo.idl)
set(TRIBO_GEN_SOURCES ${TRIBO_GEN_DIR}/tribo.cxx ${TRIBO_GEN_DIR}/triboPubSubTypes.cxx)
add_custom_command(
  OUTPUT ${TRIBO_GEN_SOURCES} ${TRIBO_GEN_DIR}/tribo.h ${TRIBO_GEN_DIR}/triboPubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TRIBO_GEN_DIR}
  COMMAND ${FASTDDSGEN} -replace -d ${TRIBO_GEN_DIR} ${TRIBO_IDL}
  DEPENDS ${TRIBO_IDL}
  COMMENT "fastddsgen: generating topic types from idl/tribo.idl"
  VERBATIM)
add_library(tribo_msgs STATIC ${TRIBO_GEN_SOURCES})
target_include_directories(tribo_msgs SYSTEM PUBLIC ${TRIBO_GEN_DIR})
target_link_libraries(tribo_msgs PUBLIC fastrtps fastcdr)
target_compile_options(tribo_msgs PRIVATE -w)
set_target_properties(tribo_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)

# --- pure libraries: no middleware ---------------------------------------------------------------------------
add_library(tribo_common STATIC common/src/profile.cpp common/src/params.cpp common/src/rt.cpp
                                common/src/signals.cpp common/src/resources.cpp common/src/data_dir.cpp)
target_include_directories(tribo_common PUBLIC common/include)
# The source tree's config/ serves only executables inside this build tree (common/data_dir.hpp).
set_source_files_properties(common/src/data_dir.cpp PROPERTIES COMPILE_DEFINITIONS
  "TRIBO_BUILD_DIR=\"${CMAKE_BINARY_DIR}\";TRIBO_SOURCE_CONFIG_DIR=\"${CMAKE_SOURCE_DIR}/config\"")
target_link_libraries(tribo_common PUBLIC yaml-cpp Threads::Threads)

add_library(tribo_control STATIC controller/src/observer.cpp controller/src/axis_controller.cpp controller/src/trajectory.cpp
                                 controller/src/config.cpp controller/src/plant_supervisor.cpp
                                 controller/src/profile_learner.cpp controller/src/envelope.cpp controller/src/axis_session.cpp)
target_include_directories(tribo_control PUBLIC controller/include)
target_link_libraries(tribo_control PUBLIC tribo_common)

add_library(tribo_plant STATIC plant_sim/src/table_model.cpp plant_sim/src/emulator.cpp plant_sim/src/command_guard.cpp
                               plant_sim/src/config.cpp)
target_include_directories(tribo_plant PUBLIC plant_sim/include)
target_link_libraries(tribo_plant PUBLIC tribo_common)

add_library(tribo_calibrate STATIC calibrate/src/breakaway.cpp calibrate/src/pitch.cpp)
target_include_directories(tribo_calibrate PUBLIC calibrate/include)
target_link_libraries(tribo_calibrate PUBLIC tribo_common tribo_plant)

if(TRIBO_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()

add_library(tribo_drive STATIC drive/src/cia402.cpp drive/src/canopen.cpp drive/src/transport.cpp
                               drive/src/virtual_drive.cpp drive/src/drive_master.cpp drive/src/pdo.cpp)
target_include_directories(tribo_drive PUBLIC drive/include)
target_link_libraries(tribo_drive PUBLIC tribo_plant)

add_library(tribo_report STATIC monitor/src/record.cpp monitor/src/report.cpp monitor/src/strokes.cpp monitor/src/circle.cpp)
target_include_directories(tribo_report PUBLIC monitor/include)
target_link_libraries(tribo_report PUBLIC tribo_common nlohmann_json::nlohmann_json PRIVATE Eigen3::Eigen)

# --- DDS glue -------------------------------------------------------------------------------------------------
add_library(tribo_dds STATIC dds/src/participant.cpp dds/src/node.cpp dds/src/security.cpp dds/src/service.cpp)
target_include_directories(tribo_dds PUBLIC dds/include)
target_link_libraries(tribo_dds PUBLIC tribo_msgs tribo_common tribo_control spdlog::spdlog CLI11::CLI11
                      PRIVATE PkgConfig::SYSTEMD)

# --- executables ----------------------------------------------------------------------------------------------
# Counts allocations inside the cycle of the running processes (replaces global operator new).
add_library(tribo_alloc_counter OBJECT common/src/alloc_counter.cpp)
target_include_directories(tribo_alloc_counter PUBLIC common/include)

add_executable(tribo-controller controller/src/controller_main.cpp $<TARGET_OBJECTS:tribo_alloc_counter>)
target_link_libraries(tribo-controller PRIVATE tribo_control tribo_dds)

add_executable(tribo-plant-sim plant_sim/src/plant_main.cpp $<TARGET_OBJECTS:tribo_alloc_counter>)
target_link_libraries(tribo-plant-sim PRIVATE tribo_plant tribo_dds)

add_executable(tribo-drive-bridge drive/src/bridge_main.cpp $<TARGET_OBJECTS:tribo_alloc_counter>)
target_link_libraries(tribo-drive-bridge PRIVATE tribo_drive tribo_dds)

add_executable(tribo-virtual-drive drive/src/virtual_drive_main.cpp)
target_link_libraries(tribo-virtual-drive PRIVATE tribo_drive tribo_dds)

add_executable(tribo-monitor monitor/src/monitor_main.cpp)
target_link_libraries(tribo-monitor PRIVATE tribo_report tribo_control tribo_dds)

# The offline twin's loop (header only): tribo-sim and the tests that pin what it shows.
add_library(tribo_sim INTERFACE)
target_include_directories(tribo_sim INTERFACE tools/include)
target_link_libraries(tribo_sim INTERFACE tribo_control tribo_plant tribo_report)
add_executable(tribo-sim tools/sim_main.cpp)
target_link_libraries(tribo-sim PRIVATE tribo_sim tribo_calibrate spdlog::spdlog CLI11::CLI11)

add_executable(tribo tools/tribo_main.cpp tools/bench.cpp tools/calibrate.cpp)
target_include_directories(tribo PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(tribo PRIVATE tribo_common tribo_report tribo_dds tribo_calibrate spdlog::spdlog CLI11::CLI11)

add_executable(tribo-pingpong bench/pingpong_main.cpp)
target_link_libraries(tribo-pingpong PRIVATE tribo_dds)

find_package(benchmark REQUIRED)
add_executable(tribo-core-benchmark bench/core_benchmark.cpp)
target_link_libraries(tribo-core-benchmark PRIVATE tribo_control benchmark::benchmark)

# --- installation and the Debian package ----------------------------------------------------------------------
add_subdirectory(packaging)

# --- tests ----------------------------------------------------------------------------------------------------
enable_testing()
add_subdirectory(tests)
