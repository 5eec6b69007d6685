add_library(wirefit_common
  src/actor.cpp
  src/byte_io.cpp
  src/experience_queue.cpp
  src/exploration.cpp
  src/learner.cpp
  src/network.cpp
  src/parameters.cpp
  src/replay_buffer.cpp
  src/sanity.cpp
  src/snapshot.cpp
  src/threaded_learner.cpp
  src/wire_fitter.cpp
)
add_library(wirefit::common ALIAS wirefit_common)
set_target_properties(wirefit_common PROPERTIES EXPORT_NAME common OUTPUT_NAME wirefit-common)
target_include_directories(wirefit_common PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(wirefit_common
  PUBLIC Threads::Threads
  PRIVATE Eigen3::Eigen ZLIB::ZLIB $<BUILD_INTERFACE:wirefit_options>)
# GCC 12 reports false positives inside Eigen's AVX-512 kernels.
set_source_files_properties(src/network.cpp PROPERTIES COMPILE_OPTIONS "-Wno-maybe-uninitialized")
