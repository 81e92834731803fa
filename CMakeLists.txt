cmake_minimum_required(VERSION 3.22)
project(tribo VERSION 0.1.0 LANGUAGES C CXX)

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
# Built as Debian builds its own (dpkg-buildflags with every hardening feature: fortified functions, the stack
# protector, read-only relocations bound at start), unless TRIBO_DPKG_BUILDFLAGS=OFF or the fuzz tree.
option(TRIBO_DPKG_BUILDFLAGS "compile and link with dpkg-buildflags' hardening flags (DEB_BUILD_MAINT_OPTIONS=hardening=+all)" ON)
find_program(DPKG_BUILDFLAGS dpkg-buildflags)
if(TRIBO_DPKG_BUILDFLAGS AND DPKG_BUILDFLAGS AND NOT TRIBO_FUZZ)
  foreach(kind CPPFLAGS CXXFLAGS LDFLAGS)
    execute_process(COMMAND ${CMAKE_COMMAND} -E env DEB_BUILD_MAINT_OPTIONS=hardening=+all ${DPKG_BUILDFLAGS} --get ${kind}
                    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE flags OUTPUT_STRIP_TRAILING_WHITESPACE
                    COMMAND_ERROR_IS_FATAL ANY)
    separate_arguments(flags UNIX_COMMAND "${flags}")
    list(REMOVE_ITEM flags -g -O2)  # the build type's (RelWithDebInfo: -O2 -g)
    if(kind STREQUAL LDFLAGS)
      add_link_options(${flags})
    else()
      add_compile_options(${flags})
    endif()
    set(TRIBO_${kind} "${flags}")
  endforeach()
  message(STATUS "dpkg-buildflags: ${TRIBO_CPPFLAGS} ${TRIBO_CXXFLAGS} | ${TRIBO_LDFLAGS}")
elseif(TRIBO_DPKG_BUILDFLAGS AND NOT TRIBO_FUZZ)
  message(WARNING "dpkg-buildflags not found (package dpkg-dev): built without Debian's hardening flags, which the "
                  "package check (tests/package/check.sh) will report")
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
find_package(ZLIB REQUIRED)  # CRC-32 of record.mcap
find_program(FASTDDSGEN fastddsgen REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)  # sd_notify: readiness and watchdog under systemd

# --- topic types: generated from the IDL at build time, never committed ---------------------------------------
set(TRIBO_GEN_DIR ${CMAKE_BINARY_DIR}/gen)
set(TRIBO_IDL ${CMAKE_SOURCE_DIR}/idl/tribo.idl)
set(TRIBO_GEN_SOURCES ${TRIBO_GEN_DIR}/tribo.cxx ${TRIBO_GEN_DIR}/triboPubSubTypes.cxx)
# ROS 2's naming (not tested here: no ROS 2 on this machine): type names as ROS 2 registers them
# (tribo::msg::dds_::MachineState_, fastddsgen -typeros2) and "rt/" before every topic, so that `ros2 topic echo
# /tribo/machine_state` sees tribo where ROS 2 is installed. Off by default: tribo's own names.
option(TRIBO_ROS2_NAMING "ROS 2 topic and type names (rt/ prefix, ::dds_:: types)" OFF)
set(TRIBO_GEN_FLAGS -replace)
if(TRIBO_ROS2_NAMING)
  list(APPEND TRIBO_GEN_FLAGS -typeros2)
endif()
add_custom_command(
  OUTPUT ${TRIBO_GEN_SOURCES} ${TRIBO_GEN_DIR}/tribo.h ${TRIBO_GEN_DIR}/triboPubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TRIBO_GEN_DIR}
  COMMAND ${FASTDDSGEN} ${TRIBO_GEN_FLAGS} -d ${TRIBO_GEN_DIR} ${TRIBO_IDL}
  DEPENDS ${TRIBO_IDL}
  COMMENT "fastddsgen: generating topic types from idl/tribo.idl"
  VERBATIM)
add_library(tribo_msgs STATIC ${TRIBO_GEN_SOURCES})
target_include_directories(tribo_msgs SYSTEM PUBLIC ${TRIBO_GEN_DIR})
target_link_libraries(tribo_msgs PUBLIC fastrtps fastcdr)
target_compile_options(tribo_msgs PRIVATE -w)
if(TRIBO_ROS2_NAMING)
  target_compile_definitions(tribo_msgs PUBLIC TRIBO_ROS2_NAMING)
endif()
set_target_properties(tribo_msgs PROPERTIES POSITION_INDEPENDENT_CODE ON)

# --- pure libraries: no middleware ---------------------------------------------------------------------------
add_library(tribo_common STATIC common/src/profile.cpp common/src/param_registry.cpp common/src/rt.cpp
                                common/src/signals.cpp common/src/resources.cpp common/src/vocabulary.cpp common/src/data_dir.cpp)
target_include_directories(tribo_common PUBLIC common/include)
# The source tree's config/ serves only executables inside this build tree (common/data_dir.hpp).
set_source_files_properties(common/src/data_dir.cpp PROPERTIES COMPILE_DEFINITIONS
  "TRIBO_BUILD_DIR=\"${CMAKE_BINARY_DIR}\";TRIBO_SOURCE_CONFIG_DIR=\"${CMAKE_SOURCE_DIR}/config\"")
target_link_libraries(tribo_common PUBLIC yaml-cpp Threads::Threads)

add_library(tribo_control STATIC controller/src/observer.cpp controller/src/estimator.cpp controller/src/compensator.cpp
                                 controller/src/standstill.cpp controller/src/shaper.cpp
                                 controller/src/axis_controller.cpp controller/src/trajectory.cpp controller/src/plant_supervisor.cpp
                                 controller/src/profile_learner.cpp controller/src/envelope.cpp controller/src/axis_session.cpp)
target_include_directories(tribo_control PUBLIC controller/include)
target_link_libraries(tribo_control PUBLIC tribo_common)

# What a plant process checks of every command before it reaches the motor (the plant-sim and the drive bridge).
add_library(tribo_command_guard STATIC guard/src/command_guard.cpp)
target_include_directories(tribo_command_guard PUBLIC guard/include)
target_link_libraries(tribo_command_guard PUBLIC tribo_common)
# The table model and its emulator on a clock.
add_library(tribo_plant STATIC plant_sim/src/table_model.cpp plant_sim/src/two_mass.cpp plant_sim/src/emulator.cpp plant_sim/src/config.cpp
                               plant_sim/src/virtual_plant.cpp)
target_include_directories(tribo_plant PUBLIC plant_sim/include)
target_link_libraries(tribo_plant PUBLIC tribo_common tribo_command_guard)

# The one registry of the parameters, composed from the sections the modules own. It includes their parameter
# headers (data and inline specs), never their code: it links none of their libraries.
add_library(tribo_params STATIC params/src/params.cpp)
target_include_directories(tribo_params PUBLIC params/include controller/include plant_sim/include drive/include
                                                monitor/include)
target_link_libraries(tribo_params PUBLIC tribo_common)

add_library(tribo_calibrate STATIC calibrate/src/breakaway.cpp calibrate/src/pitch.cpp calibrate/src/speed_curve_fit.cpp calibrate/src/tuning.cpp calibrate/src/sampled_axis.cpp calibrate/src/identify.cpp
  calibrate/src/speed_sweep.cpp calibrate/src/contact.cpp calibrate/src/scan_results.cpp
  calibrate/src/slips.cpp)
target_include_directories(tribo_calibrate PUBLIC calibrate/include)
target_link_libraries(tribo_calibrate PUBLIC tribo_common PRIVATE Eigen3::Eigen)

if(TRIBO_FUZZ)
  add_subdirectory(fuzz)
  return()
endif()

# CiA 402 over CANopen: what the bridge speaks. The virtual drive (a drive around the table model) is its own.
add_library(tribo_drive STATIC drive/src/cia402.cpp drive/src/canopen.cpp drive/src/transport.cpp
                               drive/src/drive_master.cpp drive/src/pdo.cpp)
target_include_directories(tribo_drive PUBLIC drive/include)
target_link_libraries(tribo_drive PUBLIC tribo_common)
add_library(tribo_virtual_drive STATIC drive/src/virtual_drive.cpp)
target_link_libraries(tribo_virtual_drive PUBLIC tribo_drive tribo_plant)

add_library(tribo_report STATIC monitor/src/record.cpp monitor/src/report.cpp monitor/src/metrics.cpp monitor/src/plots.cpp
                                 monitor/src/mcap_writer.cpp monitor/src/strokes.cpp monitor/src/circle.cpp)
target_include_directories(tribo_report PUBLIC monitor/include)
target_link_libraries(tribo_report PUBLIC tribo_common nlohmann_json::nlohmann_json PRIVATE Eigen3::Eigen ZLIB::ZLIB)

# --- DDS ------------------------------------------------------------------------------------------------------
# The transport: participant, security, guarded types, QoS, discovery, service notification, the conversions of
# the shared vocabulary. It includes nothing of the control core, the plant or the monitor.
add_library(tribo_dds STATIC dds/src/participant.cpp dds/src/node.cpp dds/src/security.cpp dds/src/service.cpp
            dds/src/status.cpp dds/src/host_only.cpp dds/src/machine_filter.cpp
            dds/src/fastdds_log.cpp)
target_include_directories(tribo_dds PUBLIC dds/include)
target_link_libraries(tribo_dds PUBLIC tribo_msgs tribo_common spdlog::spdlog CLI11::CLI11
                      PRIVATE PkgConfig::SYSTEMD)
# The plant processes' adapter: commands from DDS through the command guard into the plant's cycle.
add_library(tribo_plant_node INTERFACE)
target_include_directories(tribo_plant_node INTERFACE adapters/include)
target_link_libraries(tribo_plant_node INTERFACE tribo_dds tribo_params tribo_command_guard)
# The plant over DDS behind the plant interface, as a controller sees it (tribo calibrate).
add_library(tribo_dds_plant STATIC adapters/src/dds_plant.cpp)
target_include_directories(tribo_dds_plant PUBLIC adapters/include)
target_link_libraries(tribo_dds_plant PUBLIC tribo_dds)

# --- executables ----------------------------------------------------------------------------------------------
# Counts allocations inside the cycle of the running processes (replaces global operator new).
add_library(tribo_alloc_counter OBJECT common/src/alloc_counter.cpp)
target_include_directories(tribo_alloc_counter PUBLIC common/include)

# The processes: each main() (apps/) reads the one registry (params/) and runs its module's node on DDS; the
# prologue they share is apps/process.cpp.
add_library(tribo_process STATIC apps/process.cpp)
target_include_directories(tribo_process PUBLIC apps)
target_link_libraries(tribo_process PUBLIC tribo_params tribo_dds)
add_executable(tribo-controller apps/controller_main.cpp controller/node/controller_cycle.cpp
                                controller/node/controller_helper.cpp $<TARGET_OBJECTS:tribo_alloc_counter>)
target_include_directories(tribo-controller PRIVATE controller/node)
target_link_libraries(tribo-controller PRIVATE tribo_control tribo_params tribo_dds tribo_process)

add_executable(tribo-plant-sim apps/plant_main.cpp $<TARGET_OBJECTS:tribo_alloc_counter>)
target_link_libraries(tribo-plant-sim PRIVATE tribo_plant tribo_plant_node tribo_process)

add_executable(tribo-drive-bridge apps/bridge_main.cpp $<TARGET_OBJECTS:tribo_alloc_counter>)
target_link_libraries(tribo-drive-bridge PRIVATE tribo_drive tribo_plant_node tribo_process)

add_executable(tribo-virtual-drive apps/virtual_drive_main.cpp)
target_link_libraries(tribo-virtual-drive PRIVATE tribo_virtual_drive tribo_params tribo_dds tribo_process)

# record.mcap's schema: the IDL itself, compiled in (re-read whenever the IDL changes).
file(READ ${CMAKE_SOURCE_DIR}/idl/tribo.idl TRIBO_IDL_TEXT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/idl/tribo.idl)
configure_file(monitor/node/tribo_idl.cpp.in ${CMAKE_BINARY_DIR}/gen/tribo_idl.cpp @ONLY)
# The live view's server (Foxglove WebSocket protocol): no DDS, tested alone too.
find_package(OpenSSL REQUIRED)  # SHA-1 of the WebSocket handshake
add_library(tribo_websocket STATIC monitor/node/websocket.cpp)  # RFC 6455's pieces: the server's and the bench's client's
target_link_libraries(tribo_websocket PRIVATE OpenSSL::Crypto)
add_library(tribo_live STATIC monitor/node/live_server.cpp)
target_include_directories(tribo_live PUBLIC monitor/node)
target_link_libraries(tribo_live PUBLIC Threads::Threads tribo_websocket PRIVATE spdlog::spdlog nlohmann_json::nlohmann_json)
add_executable(tribo-monitor apps/monitor_main.cpp ${CMAKE_BINARY_DIR}/gen/tribo_idl.cpp)
target_link_libraries(tribo-monitor PRIVATE tribo_report tribo_params tribo_dds tribo_live tribo_process)

# The offline twin's loop (sim/): the controller's sessions on the virtual plant; tribo-sim and the tests that pin
# what it shows.
add_library(tribo_sim STATIC sim/src/offline.cpp)
target_include_directories(tribo_sim PUBLIC sim/include)
target_link_libraries(tribo_sim PUBLIC tribo_control tribo_plant tribo_params tribo_report)
add_executable(tribo-sim tools/sim_main.cpp tools/sim_family.cpp tools/sim_circle.cpp)
target_link_libraries(tribo-sim PRIVATE tribo_sim tribo_calibrate spdlog::spdlog CLI11::CLI11)
target_include_directories(tribo-sim PRIVATE ${CMAKE_SOURCE_DIR})

# tribo calibrate: the procedure (calibrate.cpp) sees only the plant interface; calibrate_plant.cpp picks the
# backend (the emulator on a virtual clock, or the plant over DDS).
add_library(tribo_calibrate_tool STATIC tools/calibrate.cpp tools/calibrate_output.cpp tools/calibrate_speed.cpp tools/calibrate_identify.cpp
  tools/tune.cpp)
target_include_directories(tribo_calibrate_tool PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(tribo_calibrate_tool PUBLIC tribo_calibrate tribo_params tribo_report spdlog::spdlog)
add_library(tribo_calibrate_plant STATIC tools/calibrate_plant.cpp)
target_include_directories(tribo_calibrate_plant PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(tribo_calibrate_plant PUBLIC tribo_dds_plant tribo_plant tribo_params)
add_executable(tribo tools/tribo_main.cpp tools/up.cpp tools/supervisor.cpp tools/requests.cpp tools/bench.cpp tools/bench_sweeps.cpp
                     tools/bench_floors.cpp tools/bench_switch.cpp tools/live_client.cpp tools/chaos.cpp
                     tools/soak.cpp)
target_include_directories(tribo PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(tribo PRIVATE tribo_params tribo_report tribo_dds tribo_calibrate_tool tribo_calibrate_plant
                      tribo_websocket spdlog::spdlog CLI11::CLI11)

add_executable(tribo-pingpong bench/pingpong_main.cpp)
target_link_libraries(tribo-pingpong PRIVATE tribo_dds)

find_package(benchmark REQUIRED)
add_executable(tribo-core-benchmark bench/core_benchmark.cpp)
target_link_libraries(tribo-core-benchmark PRIVATE tribo_control benchmark::benchmark)

# --- layers, checked over the targets (the include rules: tests/unit/layers.sh) ----------------------------------
# Every library links exactly what it includes, so an include of a layer a target does not link fails to
# compile; and these links must not exist at all.
function(tribo_link_closure target out)
  set(seen "")
  set(todo ${target})
  while(todo)
    list(POP_FRONT todo t)
    string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" t "${t}")
    if(NOT TARGET ${t} OR t IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${t})
    get_target_property(type ${t} TYPE)
    if(NOT type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(direct ${t} LINK_LIBRARIES)
      if(direct)
        list(APPEND todo ${direct})
      endif()
    endif()
    get_target_property(usage ${t} INTERFACE_LINK_LIBRARIES)
    if(usage)
      list(APPEND todo ${usage})
    endif()
  endwhile()
  set(${out} ${seen} PARENT_SCOPE)
endfunction()
function(tribo_forbid target)
  tribo_link_closure(${target} closure)
  foreach(forbidden ${ARGN})
    if(forbidden IN_LIST closure)
      message(FATAL_ERROR "layering: ${target} links ${forbidden}, which its layer must not (CMakeLists.txt, "
                          "tests/unit/layers.sh)")
    endif()
  endforeach()
endfunction()
tribo_forbid(tribo_params tribo_control tribo_plant tribo_command_guard tribo_drive tribo_report tribo_dds tribo_msgs)
tribo_forbid(tribo_dds tribo_params tribo_control tribo_plant tribo_command_guard tribo_report tribo_drive tribo_calibrate)
tribo_forbid(tribo_control tribo_dds tribo_msgs tribo_plant)
tribo_forbid(tribo_plant tribo_dds tribo_msgs tribo_control)
tribo_forbid(tribo_report tribo_dds tribo_msgs tribo_control tribo_plant)
tribo_forbid(tribo_sim tribo_dds tribo_msgs)
tribo_forbid(tribo-monitor tribo_control tribo_plant tribo_command_guard)
tribo_forbid(tribo-drive-bridge tribo_plant tribo_virtual_drive tribo_control)
tribo_forbid(tribo-plant-sim tribo_control)
tribo_forbid(tribo-controller tribo_plant tribo_command_guard)
tribo_forbid(tribo_calibrate tribo_plant tribo_dds tribo_control)
tribo_forbid(tribo_calibrate_tool tribo_plant tribo_dds tribo_dds_plant tribo_control)
tribo_forbid(tribo_dds_plant tribo_plant tribo_command_guard tribo_control)

# --- installation and the Debian package ----------------------------------------------------------------------
add_subdirectory(packaging)

# --- tests ----------------------------------------------------------------------------------------------------
enable_testing()
add_subdirectory(tests)
