include(GoogleTest)

# Unit tests of the learning core, one file per unit.
add_executable(wirefit-common-tests
  unit/adaptive_thinks_test.cpp
  unit/batch_trainer_test.cpp
  unit/experience_queue_test.cpp
  unit/exploration_test.cpp
  unit/fast_tanh_test.cpp
  unit/following_scaling_test.cpp
  unit/learner_test.cpp
  unit/learning_test.cpp
  unit/network_test.cpp
  unit/replay_buffer_test.cpp
  unit/think_engine_test.cpp
  unit/threaded_learner_test.cpp
  unit/weight_mailbox_test.cpp
  unit/wire_fitter_test.cpp
)
target_link_libraries(wirefit-common-tests PRIVATE wirefit::common Eigen3::Eigen GTest::gtest_main wirefit_options)
gtest_discover_tests(wirefit-common-tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# The allocation tests replace global operator new, so they get a binary of their own.
add_executable(wirefit-alloc-tests unit/allocation_test.cpp)
target_link_libraries(wirefit-alloc-tests PRIVATE wirefit::client wirefit::server GTest::gtest_main wirefit_options)
# GCC 12 misreads the replaced global operator new/delete pair.
target_compile_options(wirefit-alloc-tests PRIVATE -Wno-mismatched-new-delete)
gtest_discover_tests(wirefit-alloc-tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

add_subdirectory(bench)

add_executable(wirefit-sim-tests sim/boat_test.cpp sim/cartpole_test.cpp sim/track1d_test.cpp
               sim/delayed_plant_test.cpp sim/control_loop_test.cpp sim/nomad_test.cpp
               sim/hydra_test.cpp sim/pendulum_test.cpp sim/reacher_test.cpp
               sim/sparse_and_swingup_test.cpp
               sim/transforms_test.cpp)
target_link_libraries(wirefit-sim-tests PRIVATE wirefit::sim GTest::gtest_main wirefit_options)
gtest_discover_tests(wirefit-sim-tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# Command-line contracts of the programs (exit codes, JSON keys).
add_test(NAME cli.sim_and_inspect
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_test.sh
                 $<TARGET_FILE:wirefit-sim> $<TARGET_FILE:wirefit-inspect> $<TARGET_FILE:wirefit-server>
                 $<TARGET_FILE:wirefit-keygen>)
set_tests_properties(cli.sim_and_inspect PROPERTIES TIMEOUT 300 LABELS programs)

# The wire format and snapshot reassembly.
add_executable(wirefit-proto-tests proto/datagram_test.cpp proto/auth_test.cpp proto/snapshot_test.cpp
               proto/url_test.cpp)
target_link_libraries(wirefit-proto-tests PRIVATE wirefit::proto wirefit::link PkgConfig::SODIUM GTest::gtest_main wirefit_options)
gtest_discover_tests(wirefit-proto-tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# The DDS types, QoS and addresses on loopback (PROTOCOL.md §9). Not under
# ThreadSanitizer: the Cyclone DDS library is not instrumented.
if(NOT WIREFIT_TSAN)
  add_executable(wirefit-dds-tests dds/dds_test.cpp)
  target_link_libraries(wirefit-dds-tests PRIVATE wirefit::dds wirefit_link_dds wirefit::link GTest::gtest_main wirefit_options)
  gtest_discover_tests(wirefit-dds-tests DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS dds ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/deploy/cyclonedds-loopback.xml"
                                  TIMEOUT 120)
endif()

# The act client on its own, and the server's experience log.
add_executable(wirefit-client-tests client/client_test.cpp server/experience_log_test.cpp server/http_test.cpp
               server/session_creation_test.cpp server/usable_memory_test.cpp)
target_link_libraries(wirefit-client-tests PRIVATE wirefit::client wirefit::server GTest::gtest_main
                      nlohmann_json::nlohmann_json wirefit_options)
gtest_discover_tests(wirefit-client-tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# Multi-process client/server tests: real wirefit-server and wirefit-sim processes on loopback.
add_executable(wirefit-integration-tests integration/client_server_test.cpp integration/robustness_test.cpp
               integration/security_test.cpp integration/key_holder_test.cpp integration/durability_test.cpp)
target_link_libraries(wirefit-integration-tests PRIVATE wirefit::client wirefit::server GTest::gtest_main
                      nlohmann_json::nlohmann_json Boost::headers wirefit_options)
target_compile_definitions(wirefit-integration-tests PRIVATE
  WIREFIT_SERVER_BIN="$<TARGET_FILE:wirefit-server>" WIREFIT_SIM_BIN="$<TARGET_FILE:wirefit-sim>")
add_dependencies(wirefit-integration-tests wirefit-server wirefit-sim)
gtest_discover_tests(wirefit-integration-tests DISCOVERY_TIMEOUT 60 TEST_FILTER "-*Fleet*"
                     PROPERTIES LABELS integration TIMEOUT 300 RUN_SERIAL TRUE
                                ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/deploy/cyclonedds-loopback.xml")
# The fleet interleaves eight robots' experiences in one session in the order they arrive, so its
# learner differs from run to run: labelled stochastic, its failure rate measured (docs/RESULTS.md,
# "A fleet").
gtest_discover_tests(wirefit-integration-tests DISCOVERY_TIMEOUT 60 TEST_FILTER "*Fleet*"
                     PROPERTIES LABELS stochastic TIMEOUT 300 RUN_SERIAL TRUE)

# The behavioural client/server suite over every transport: the in-process bus
# (the only one under ThreadSanitizer), UDP and Cyclone DDS with server processes.
add_executable(wirefit-transport-tests integration/transport_suite_test.cpp)
target_link_libraries(wirefit-transport-tests PRIVATE wirefit::sim wirefit::client wirefit::server GTest::gtest_main
                      nlohmann_json::nlohmann_json Boost::headers wirefit_options)
target_compile_definitions(wirefit-transport-tests PRIVATE
  WIREFIT_SERVER_BIN="$<TARGET_FILE:wirefit-server>" WIREFIT_SIM_BIN="$<TARGET_FILE:wirefit-sim>")
add_dependencies(wirefit-transport-tests wirefit-server)
gtest_discover_tests(wirefit-transport-tests DISCOVERY_TIMEOUT 60
                     PROPERTIES LABELS integration TIMEOUT 300 RUN_SERIAL TRUE
                                ENVIRONMENT "CYCLONEDDS_URI=file://${PROJECT_SOURCE_DIR}/deploy/cyclonedds-loopback.xml")

# Install, then build and run an out-of-tree robot project against the package
# (not in sanitizer builds: the installed libraries would need the sanitizer runtime).
if(NOT WIREFIT_SANITIZE)
  add_test(NAME install.find_package_example
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
  # Each builds a project or a package: 80 s on a quiet machine, several times that on a loaded one.
  set_tests_properties(install.find_package_example PROPERTIES TIMEOUT 1200 LABELS programs)
  add_test(NAME install.debian_package
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/deb_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
  set_tests_properties(install.debian_package PROPERTIES TIMEOUT 1200 LABELS programs)
  add_test(NAME server.dashboard_in_a_browser
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/dashboard_test.sh $<TARGET_FILE:wirefit-server>
                   $<TARGET_FILE:wirefit-sim> ${CMAKE_BINARY_DIR}/dashboard.png)
  set_tests_properties(server.dashboard_in_a_browser PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 LABELS programs)
  add_test(NAME install.monitoring_dashboard
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/monitoring_test.sh $<TARGET_FILE:wirefit-server>
                   $<TARGET_FILE:wirefit-sim> ${CMAKE_SOURCE_DIR})
  set_tests_properties(install.monitoring_dashboard PROPERTIES TIMEOUT 300 LABELS programs)
  # Both install from this build tree.
  set_tests_properties(install.find_package_example install.debian_package PROPERTIES RESOURCE_LOCK install)
endif()
