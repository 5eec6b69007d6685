# The client's objects, compiled once: the static wirefit::client that this
# tree's programs and tests link (with Cyclone DDS linked in), and the
# installed shared library take the same objects.
add_library(wirefit_client_objects OBJECT src/client.cpp src/local_backend.cpp src/remote_backend.cpp
            src/transport.cpp src/datagram_transport.cpp
            src/datagram_receive.cpp src/client_handshake.cpp src/resend_ring.cpp src/server_set.cpp)
target_include_directories(wirefit_client_objects PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wirefit_client_objects PUBLIC wirefit::common wirefit::proto
                      PRIVATE wirefit::link Boost::headers wirefit_options)
wirefit_add_library(client $<TARGET_OBJECTS:wirefit_client_objects>)
target_link_libraries(wirefit_client PUBLIC wirefit::common wirefit::proto PRIVATE wirefit_link_open wirefit_link_dds wirefit::link)

# What a robot project links once wirefit is installed (wirefit::client of
# find_package(wirefit)): one shared object holding the client, the protocol
# and the learning core, so that the project needs the public headers and
# nothing else: no development package of Eigen, Boost, zlib or libsodium.
# It holds the very objects the tree's programs link (CMakeLists.txt, "One
# build of everything"). Cyclone DDS is not linked: the first dds:// address
# loads libwirefit-dds.so from the client library's own directory
# (src/dds_loader.cpp), so a robot that learns in process or over UDP never
# loads DDS or what it needs (OpenSSL, iceoryx). Sanitizer builds make no
# shared object.
if(WIREFIT_SHARED_OBJECTS)
  add_library(wirefit_client_shared SHARED src/dds_loader.cpp
              $<TARGET_OBJECTS:wirefit_client_objects> $<TARGET_OBJECTS:wirefit_link> $<TARGET_OBJECTS:wirefit_link_open>
              $<TARGET_OBJECTS:wirefit_proto> $<TARGET_OBJECTS:wirefit_common>)
  target_include_directories(wirefit_client_shared PRIVATE ${PROJECT_SOURCE_DIR}/proto/link/include)
  set_target_properties(wirefit_client_shared PROPERTIES EXPORT_NAME client OUTPUT_NAME wirefit-client
                        VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  target_compile_definitions(wirefit_client_shared PRIVATE
    WIREFIT_DDS_PLUGIN="libwirefit-dds.so.${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}")
  target_include_directories(wirefit_client_shared PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/common/include>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/proto/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  # Every object of the core, the protocol and the links is in it, also those only a robot's own
  # code calls (proto::read_key_file, wirefit::to_string, ...).
  target_link_libraries(wirefit_client_shared
    PUBLIC Threads::Threads
    PRIVATE PkgConfig::SODIUM ZLIB::ZLIB Boost::headers ${CMAKE_DL_LIBS} $<BUILD_INTERFACE:wirefit_options>)

  # The DDS link as a module of the client library: its entry point is
  # wirefit_dds_link_open (src/dds_plugin.cpp), which takes dds_link.cpp's
  # open_dds_link from wirefit_link_dds; the rest it needs comes from the
  # client library.
  add_library(wirefit_dds_plugin SHARED src/dds_plugin.cpp)
  set_target_properties(wirefit_dds_plugin PROPERTIES OUTPUT_NAME wirefit-dds
                        VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  target_link_libraries(wirefit_dds_plugin PRIVATE wirefit_link_dds wirefit_client_shared wirefit::dds
                        Boost::headers wirefit_options)
endif()
