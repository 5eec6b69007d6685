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

# The DDS types (idl/wirefit.idl, compiled by Cyclone DDS's idlc into
# wirefit.h and wirefit.c) and their topics, QoS and addresses (PROTOCOL.md
# §9). Not installed: a robot's build needs none of it.
idlc_generate(TARGET wirefit_dds_types FILES ${CMAKE_CURRENT_SOURCE_DIR}/idl/wirefit.idl)
add_library(wirefit_dds STATIC dds/src/qos.cpp)
add_library(wirefit::dds ALIAS wirefit_dds)
target_include_directories(wirefit_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/dds/include)
target_link_libraries(wirefit_dds PUBLIC wirefit_dds_types CycloneDDS::ddsc PRIVATE wirefit_options)

# Compiled position-independent: the installed client library takes them whole.
set_target_properties(wirefit_dds_types wirefit_dds PROPERTIES POSITION_INDEPENDENT_CODE ON)

# What carries the datagrams (wirefit/link/link.hpp): UDP, Cyclone DDS, an
# in-process bus. The installed client library compiles the same sources
# (client/CMakeLists.txt), hence the list.
set(WIREFIT_LINK_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/link/src/udp_link.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/link/src/memory_link.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/link/src/dds_link.cpp)
set(WIREFIT_LINK_SOURCES ${WIREFIT_LINK_SOURCES} PARENT_SCOPE)
add_library(wirefit_link STATIC ${WIREFIT_LINK_SOURCES})
add_library(wirefit::link ALIAS wirefit_link)
target_include_directories(wirefit_link PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/link/include)
target_link_libraries(wirefit_link PUBLIC wirefit::proto Boost::headers PRIVATE wirefit::dds wirefit_options)
