set(WIREFIT_CODEC_SOURCES
  src/byte_io.cpp
  src/parameter_record.cpp
  src/snapshot_codec.cpp
)
wirefit_add_library(proto
  src/auth.cpp
  src/datagram.cpp
  src/endpoint.cpp
  src/snapshot_assembler.cpp
  ${WIREFIT_CODEC_SOURCES}
)
target_link_libraries(wirefit_proto PUBLIC wirefit::common PRIVATE PkgConfig::SODIUM ZLIB::ZLIB)
# A position-independent twin, for the shared objects: the Python module and
# the installed client library.
add_library(wirefit_proto_pic STATIC EXCLUDE_FROM_ALL src/auth.cpp src/datagram.cpp src/endpoint.cpp
            src/snapshot_assembler.cpp ${WIREFIT_CODEC_SOURCES})
set_target_properties(wirefit_proto_pic PROPERTIES POSITION_INDEPENDENT_CODE ON)
# It names wirefit_common_pic's headers but not the library, which whoever links it links too
# (the client library takes both whole).
target_include_directories(wirefit_proto_pic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           $<TARGET_PROPERTY:wirefit_common_pic,INTERFACE_INCLUDE_DIRECTORIES>)
target_link_libraries(wirefit_proto_pic PUBLIC Threads::Threads PRIVATE PkgConfig::SODIUM ZLIB::ZLIB wirefit_options)
