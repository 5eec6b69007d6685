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
# The snapshot codec alone, position-independent, for the Python module (a
# shared object that reads snapshot files and needs nothing of the protocol).
add_library(wirefit_codec_pic STATIC EXCLUDE_FROM_ALL ${WIREFIT_CODEC_SOURCES})
set_target_properties(wirefit_codec_pic PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_include_directories(wirefit_codec_pic PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wirefit_codec_pic PUBLIC wirefit_common_pic PRIVATE ZLIB::ZLIB wirefit_options)
