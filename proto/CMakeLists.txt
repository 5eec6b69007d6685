wirefit_add_library(proto
  src/auth.cpp
  src/datagram.cpp
  src/endpoint.cpp
  src/snapshot_assembler.cpp
)
target_link_libraries(wirefit_proto PUBLIC wirefit::common PRIVATE PkgConfig::SODIUM)
