wirefit_add_library(common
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
  src/think_engine.cpp
  src/threaded_learner.cpp
  src/wire_fitter.cpp
)
target_link_libraries(wirefit_common
  PUBLIC Threads::Threads
  PRIVATE Eigen3::Eigen ZLIB::ZLIB)
# GCC 12 reports false positives inside Eigen's AVX-512 kernels.
set_source_files_properties(src/network.cpp PROPERTIES COMPILE_OPTIONS "-Wno-maybe-uninitialized")
