include(GoogleTest)

# Unit tests of the learning core, one file per unit.
add_executable(wirefit-common-tests
  unit/adaptive_thinks_test.cpp
  unit/experience_queue_test.cpp
  unit/exploration_test.cpp
  unit/fast_tanh_test.cpp
  unit/learner_test.cpp
  unit/learning_test.cpp
  unit/network_test.cpp
  unit/replay_buffer_test.cpp
  unit/snapshot_test.cpp
  unit/threaded_learner_test.cpp
  unit/weight_mailbox_test.cpp
  unit/wire_fitter_test.cpp
)
target_link_libraries(wirefit-common-tests PRIVATE wirefit::common GTest::gtest_main wirefit_options)
gtest_discover_tests(wirefit-common-tests DISCOVERY_TIMEOUT 60)

# The allocation tests replace global operator new, so they get a binary of their own.
add_executable(wirefit-alloc-tests unit/allocation_test.cpp)
target_link_libraries(wirefit-alloc-tests PRIVATE wirefit::common GTest::gtest_main wirefit_options)
gtest_discover_tests(wirefit-alloc-tests DISCOVERY_TIMEOUT 60)

add_subdirectory(bench)
