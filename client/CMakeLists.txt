wirefit_add_library(client
  src/client.cpp
  src/udp_transport.cpp
)
target_link_libraries(wirefit_client PUBLIC wirefit::common wirefit::proto PRIVATE Boost::headers)
