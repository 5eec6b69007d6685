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

# The DDS types (idl/wirefit.idl, compiled by Cyclone DDS's idlc into
# wirefit.h and wirefit.c) and their topics, QoS and addresses (PROTOCOL.md
# §9). Not installed: a robot's build needs none of it.
idlc_generate(TARGET wirefit_dds_types FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/wirefit.idl)
add_library(wirefit_dds STATIC dds/src/qos.cpp)
add_library(wirefit::dds ALIAS wirefit_dds)
target_include_directories(wirefit_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/dds/include)
target_link_libraries(wirefit_dds PUBLIC wirefit_dds_types CycloneDDS::ddsc PRIVATE wirefit_options)

# What carries the datagrams (wirefit/link/link.hpp): UDP and an in-process
# bus in wirefit::link; Cyclone DDS in wirefit_link_dds, which the tree's
# programs link and the installed client library loads on demand
# (wirefit_dds_plugin, client/CMakeLists.txt).
add_library(wirefit_link STATIC link/src/udp_link.cpp link/src/memory_link.cpp link/src/url.cpp)
add_library(wirefit::link ALIAS wirefit_link)
target_include_directories(wirefit_link PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/link/include)
target_link_libraries(wirefit_link PUBLIC wirefit::proto Boost::headers PRIVATE wirefit_options)
add_library(wirefit_link_dds STATIC link/src/dds_link.cpp link/src/dds_direct.cpp)
target_include_directories(wirefit_link_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/link/include)
target_link_libraries(wirefit_link_dds PRIVATE wirefit_link wirefit::dds Boost::headers wirefit_options)
# link::open_link, the link an address names, for the transports: above both (it reaches
# make_dds_link); the installed client library takes its object with dds_loader.cpp instead.
add_library(wirefit_link_open STATIC link/src/open_link.cpp)
target_link_libraries(wirefit_link_open PUBLIC wirefit_link PRIVATE wirefit_link_dds wirefit_options)
