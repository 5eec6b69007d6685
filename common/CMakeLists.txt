set(WIREFIT_COMMON_SOURCES
  src/actor.cpp
  src/batch_trainer.cpp
  src/experience_queue.cpp
  src/exploration.cpp
  src/learner.cpp
  src/network.cpp
  src/parameters.cpp
  src/replay_buffer.cpp
  src/sanity.cpp
  src/snapshot.cpp
  src/think_engine.cpp
  src/threaded_learner.cpp
  src/wire_fitter.cpp
)
wirefit_add_library(common ${WIREFIT_COMMON_SOURCES})
target_link_libraries(wirefit_common
  PUBLIC Threads::Threads
  PRIVATE Eigen3::Eigen)
# The parameter record as JSON (parameter_json.hpp), for the programs and the server's /status;
# not installed: a robot's build needs no JSON library.
add_library(wirefit_parameter_json INTERFACE)
target_include_directories(wirefit_parameter_json INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/json)
target_link_libraries(wirefit_parameter_json INTERFACE wirefit::common nlohmann_json::nlohmann_json)

# GCC 12 reports false positives inside Eigen's AVX-512 kernels.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/network.cpp src/batch_trainer.cpp PROPERTIES COMPILE_OPTIONS "-Wno-maybe-uninitialized")
endif()
