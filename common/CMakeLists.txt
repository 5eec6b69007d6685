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
# A position-independent twin for the Python module (a shared object), built
# only when the module is. The programs keep the default code generation:
# PIC changes what the compiler inlines and fuses, and with it the learning's
# last bits (the learned results are chaotic in them).
add_library(wirefit_common_pic STATIC EXCLUDE_FROM_ALL ${WIREFIT_COMMON_SOURCES})
set_target_properties(wirefit_common_pic PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(wirefit_common_pic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wirefit_common_pic PUBLIC Threads::Threads PRIVATE Eigen3::Eigen wirefit_options)
# GCC 12 reports false positives inside Eigen's AVX-512 kernels.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set_source_files_properties(src/network.cpp src/batch_trainer.cpp PROPERTIES COMPILE_OPTIONS "-Wno-maybe-uninitialized")
endif()
