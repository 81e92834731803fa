include(GoogleTest)

add_executable(tribo_unit_tests
  unit/profile_test.cpp
  unit/params_test.cpp
  unit/observer_test.cpp
  unit/table_model_test.cpp unit/two_mass_test.cpp unit/tuning_test.cpp unit/strokes_test.cpp unit/identify_test.cpp
  unit/emulator_test.cpp
  unit/record_test.cpp
  unit/supervisor_test.cpp
  unit/drive_test.cpp
  unit/drive_master_test.cpp
  unit/calibrate_test.cpp
  unit/beyond_paper_test.cpp
  unit/envelope_test.cpp
  unit/liveness_test.cpp
  unit/lugre_test.cpp
  unit/presliding_test.cpp
  unit/trajectory_test.cpp
  unit/circle_test.cpp
  unit/axis_session_test.cpp
  unit/stages_test.cpp
  unit/mcap_test.cpp
  unit/live_server_test.cpp
  unit/offline_session_test.cpp
  unit/friction_map_test.cpp unit/speed_sweep_test.cpp ${CMAKE_SOURCE_DIR}/tools/sim_family.cpp
  unit/switch_floor_test.cpp ${CMAKE_SOURCE_DIR}/tools/bench_switch.cpp)
target_include_directories(tribo_unit_tests PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(tribo_unit_tests PRIVATE tribo_control tribo_plant tribo_drive tribo_virtual_drive tribo_report tribo_calibrate tribo_sim tribo_live
  GTest::gtest_main)
target_compile_definitions(tribo_unit_tests PRIVATE TRIBO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(tribo_unit_tests DISCOVERY_TIMEOUT 30)

# Counts heap allocations during control cycles: its own binary, because it replaces global operator new.
add_executable(tribo_alloc_tests unit/cycle_allocation_test.cpp)
target_link_libraries(tribo_alloc_tests PRIVATE tribo_sim GTest::gtest_main)
gtest_discover_tests(tribo_alloc_tests DISCOVERY_TIMEOUT 30)

# The DDS glue: the guarded topic types, the status row's fill and read (no network); the real-time threads of a
# participant on the loopback.
add_executable(tribo_dds_tests unit/guarded_type_test.cpp unit/status_row_test.cpp unit/machine_key_test.cpp
  unit/realtime_threads_test.cpp)
target_link_libraries(tribo_dds_tests PRIVATE tribo_dds GTest::gtest_main)
target_compile_definitions(tribo_dds_tests PRIVATE TRIBO_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(tribo_dds_tests DISCOVERY_TIMEOUT 30)

# The layers of the design (STYLE.md, point 1; issue 16): the include rules here, the link rules at configure time.
add_test(NAME LayersFollowTheDesign COMMAND ${CMAKE_SOURCE_DIR}/tests/unit/layers.sh ${CMAKE_SOURCE_DIR})

# A misbehaving controller for the plant-protection tests (test code, never installed).
add_executable(tribo-test-commander integration/bad_commander.cpp)
target_link_libraries(tribo-test-commander PRIVATE tribo_dds)

# Another type on tribo's command topic, for the wrong-type test (test code, never installed): its own IDL,
# generated at build time as tribo's is.
set(TRIBO_FOREIGN_GEN ${CMAKE_CURRENT_BINARY_DIR}/gen)
add_custom_command(
  OUTPUT ${TRIBO_FOREIGN_GEN}/foreign.cxx ${TRIBO_FOREIGN_GEN}/foreignPubSubTypes.cxx
         ${TRIBO_FOREIGN_GEN}/foreign.h ${TRIBO_FOREIGN_GEN}/foreignPubSubTypes.h
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TRIBO_FOREIGN_GEN}
  COMMAND ${FASTDDSGEN} -replace -d ${TRIBO_FOREIGN_GEN} ${CMAKE_CURRENT_SOURCE_DIR}/integration/foreign.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/integration/foreign.idl
  COMMENT "fastddsgen: generating the test's foreign types"
  VERBATIM)
add_executable(tribo-test-foreign integration/foreign_writer.cpp ${TRIBO_FOREIGN_GEN}/foreign.cxx
  ${TRIBO_FOREIGN_GEN}/foreignPubSubTypes.cxx)
target_include_directories(tribo-test-foreign SYSTEM PRIVATE ${TRIBO_FOREIGN_GEN})
target_link_libraries(tribo-test-foreign PRIVATE tribo_dds)

# Another vendor's DDS (issue 18, item 3): Cyclone DDS reads tribo's topics, with the types its own idlc generates
# from idl/tribo.idl at build time (test code, never installed).
find_package(CycloneDDS REQUIRED)
idlc_generate(TARGET tribo_cyclone_types FILES ${CMAKE_SOURCE_DIR}/idl/tribo.idl WARNINGS no-implicit-extensibility)
add_executable(tribo-test-cyclone integration/cyclone_reader.c)
target_link_libraries(tribo-test-cyclone PRIVATE tribo_cyclone_types CycloneDDS::ddsc)

# Real processes over DDS on this host.
add_executable(tribo_integration_tests integration/live_loop_test.cpp integration/bench_test.cpp
  integration/plant_protection_test.cpp integration/swap_test.cpp
  integration/standby_test.cpp integration/bad_commands_test.cpp
  integration/monitor_test.cpp integration/two_hosts_test.cpp integration/fleet_test.cpp
  integration/configure_test.cpp integration/drive_bridge_test.cpp integration/calibrate_test.cpp integration/security_test.cpp
  integration/foreign_type_test.cpp integration/stranger_test.cpp integration/service_test.cpp
  integration/machine_test.cpp integration/cyclone_test.cpp integration/lockstep_test.cpp
  integration/stop_test.cpp integration/tune_test.cpp ${CMAKE_SOURCE_DIR}/tools/live_client.cpp)
target_link_libraries(tribo_integration_tests PRIVATE tribo_report tribo_common tribo_websocket GTest::gtest_main)
target_include_directories(tribo_integration_tests PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_definitions(tribo_integration_tests PRIVATE TRIBO_BIN_DIR="$<TARGET_FILE_DIR:tribo>"
  TRIBO_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  TRIBO_TEST_BIN_DIR="$<TARGET_FILE_DIR:tribo-test-commander>" TRIBO_UNIT_DIR="${TRIBO_UNIT_DIR}")
add_dependencies(tribo_integration_tests tribo tribo-sim tribo-controller tribo-plant-sim tribo-monitor tribo-pingpong
  tribo-drive-bridge tribo-virtual-drive
  tribo-test-commander tribo-test-foreign tribo-test-cyclone)
gtest_discover_tests(tribo_integration_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

# record.mcap of a live run, read by the reference readers (npm: @mcap/core, @foxglove/omgidl-*; issue 18).
add_test(NAME McapRecord.TheReferenceReadersReadALiveRunAndItsTicksAreTheRecordsRows
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/node/mcap_live.sh ${CMAKE_BINARY_DIR})
set_tests_properties(McapRecord.TheReferenceReadersReadALiveRunAndItsTicksAreTheRecordsRows PROPERTIES
                     RUN_SERIAL TRUE TIMEOUT 300)

# The live view during a run: the reference Foxglove client and bad clients against the monitor (issue 18).
add_test(NAME LiveView.TheReferenceClientSeesTheRecordedTicksWhileBadClientsChangeNothing
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/node/live_view.sh ${CMAKE_BINARY_DIR})
set_tests_properties(LiveView.TheReferenceClientSeesTheRecordedTicksWhileBadClientsChangeNothing PROPERTIES
                     RUN_SERIAL TRUE TIMEOUT 300)

# The parameters page is the registry's table (scripts/docs-params writes it).
add_test(NAME ParametersDocIsCurrent
         COMMAND ${CMAKE_SOURCE_DIR}/tests/unit/params_doc_current.sh $<TARGET_FILE:tribo> ${CMAKE_SOURCE_DIR}/docs/parameters.md)
