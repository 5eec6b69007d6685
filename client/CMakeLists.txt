set(WIREFIT_CLIENT_SOURCES src/client.cpp src/transport.cpp src/datagram_transport.cpp)
wirefit_add_library(client ${WIREFIT_CLIENT_SOURCES})
target_link_libraries(wirefit_client PUBLIC wirefit::common wirefit::proto PRIVATE wirefit::link Boost::headers)

# What a robot project links once wirefit is installed (wirefit::client of
# find_package(wirefit)): one shared object holding the client, the protocol
# and the learning core, so that the project needs the public headers and
# nothing else: no development package of Eigen, Boost, zlib or libsodium.
# The programs and tests in this tree link the static libraries above (the
# position-independent code of a shared object changes the learning's last
# bits, README "Tests"); sanitizer builds make no shared object.
if(WIREFIT_SHARED_OBJECTS)
  add_library(wirefit_client_shared SHARED ${WIREFIT_CLIENT_SOURCES} ${WIREFIT_LINK_SOURCES})
  target_include_directories(wirefit_client_shared PRIVATE ${PROJECT_SOURCE_DIR}/proto/link/include)
  set_target_properties(wirefit_client_shared PROPERTIES EXPORT_NAME client OUTPUT_NAME wirefit-client
                        VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  target_include_directories(wirefit_client_shared PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/common/include>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/proto/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  # Every symbol of the core and the protocol is in it, also those only a robot's own code calls
  # (proto::read_key_file, wirefit::to_string, ...).
  target_link_libraries(wirefit_client_shared
    PUBLIC Threads::Threads
    PRIVATE "$<LINK_LIBRARY:WHOLE_ARCHIVE,wirefit_proto_pic,wirefit_common_pic>" wirefit_dds Boost::headers
            $<BUILD_INTERFACE:wirefit_options>)
endif()
