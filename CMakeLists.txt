cmake_minimum_required(VERSION 3.25)
project(wirefit VERSION 0.1.0 LANGUAGES C CXX)  # C: the idlc-generated DDS types

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# One build of everything: the libraries are compiled position-independent
# once, and the programs and tests of this tree link the very objects the
# installed shared library holds (client/CMakeLists.txt), so a robot's
# program built on the install computes what the tree's programs compute,
# bit for bit (tests/install/lockstep).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(WIREFIT_NATIVE "Optimise for this machine's CPU (-march=native); off for portable packages" OFF)
option(WIREFIT_BUILD_TESTS "Build the tests" ON)
option(WIREFIT_BUILD_BENCHMARKS "Build wirefit-bench" ON)
option(WIREFIT_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(WIREFIT_TSAN "Build with the thread sanitizer" OFF)
option(WIREFIT_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; the fuzz preset)" OFF)

include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Boost 1.74 REQUIRED)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)  # datagram tags and keys
find_package(CycloneDDS 0.10 REQUIRED)  # the DDS transport's types and QoS (proto/dds)

# Warnings and options shared by every target of the project (not exported).
add_library(wirefit_options INTERFACE)
target_compile_options(wirefit_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion
                       # wirefit's functions are not meant to be interposed: inline and fuse them
                       # across a translation unit as a non-PIC build would.
                       -fno-semantic-interposition)
if(WIREFIT_NATIVE)
  target_compile_options(wirefit_options INTERFACE -march=native)
endif()
if(WIREFIT_SANITIZE)
  target_compile_options(wirefit_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(wirefit_options INTERFACE -fsanitize=address,undefined)
endif()
if(WIREFIT_TSAN)
  target_compile_options(wirefit_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(wirefit_options INTERFACE -fsanitize=thread)
endif()
if(WIREFIT_FUZZ)
  target_compile_options(wirefit_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined
                         -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(wirefit_options INTERFACE -fsanitize=address,undefined)
endif()

# One library per folder: wirefit_<name>, exported as wirefit::<name>, its
# public headers in <folder>/include.
function(wirefit_add_library name)
  add_library(wirefit_${name} ${ARGN})
  add_library(wirefit::${name} ALIAS wirefit_${name})
  set_target_properties(wirefit_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME wirefit-${name})
  target_include_directories(wirefit_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(wirefit_${name} PRIVATE $<BUILD_INTERFACE:wirefit_options>)
endfunction()

# Sanitizer and fuzzing builds make no shared objects (no Python module, no
# installed client library): those would need the sanitizer runtimes.
if(WIREFIT_SANITIZE OR WIREFIT_TSAN OR WIREFIT_FUZZ)
  set(WIREFIT_SHARED_OBJECTS OFF)
else()
  set(WIREFIT_SHARED_OBJECTS ON)
endif()

# Command-line parsing shared by the programs (exit statuses for bad options).
add_library(wirefit_command_line INTERFACE)
target_include_directories(wirefit_command_line INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/cli)
target_link_libraries(wirefit_command_line INTERFACE CLI11::CLI11)

add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(client)
add_subdirectory(server)
add_subdirectory(sim)
add_subdirectory(tools)

if(WIREFIT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

# The Python module for analysis (not in sanitizer builds: Python would need the sanitizer runtime).
if(WIREFIT_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()

if(WIREFIT_SHARED_OBJECTS)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)  # Debian's, with python3-numpy
  endif()
  add_subdirectory(python)
endif()

# Install: headers, the client library a robot embeds (one shared object),
# the daemon, and a CMake package so that a robot project does
# find_package(wirefit) and links wirefit::client (client/example is such a
# project).
if(WIREFIT_SHARED_OBJECTS)
  install(TARGETS wirefit_client_shared EXPORT wirefitTargets
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  # Cyclone DDS for dds:// addresses, loaded by the client library the first
  # time a robot asks for one (a robot on UDP or in process never loads it).
  install(TARGETS wirefit_dds_plugin LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT wirefitTargets NAMESPACE wirefit:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/wirefit)
  include(CMakePackageConfigHelpers)
  configure_package_config_file(cmake/wirefitConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/wirefitConfig.cmake
                                INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/wirefit)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/wirefitConfigVersion.cmake
                                   COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/wirefitConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/wirefitConfigVersion.cmake
          DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/wirefit)
endif()
install(TARGETS wirefit-server wirefit-keygen RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY common/include/ proto/include/ client/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES proto/PROTOCOL.md proto/SNAPSHOT.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES deploy/wirefit-server.conf DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/wirefit)
install(FILES deploy/wirefit-server.service DESTINATION lib/systemd/system)
install(DIRECTORY deploy/monitoring/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/monitoring)

# The Debian package: cpack -G DEB --config build/release/CPackConfig.cmake
# (docs/EMBEDDING.md, the Debian package). Everything above, laid out for Debian
# (cmake/deb-layout.cmake): /usr/bin, /usr/include, /usr/lib/cmake/wirefit,
# /etc/wirefit (a conffile), /usr/lib/systemd/system.
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME wirefit)
set(CPACK_PACKAGE_VENDOR wirefit)
set(CPACK_PACKAGE_CONTACT "wirefit maintainers <wirefit@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Q-learning of continuous robot controllers (WFNN): think server, act client library, simulators")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
# The shared libraries of the programs and of libwirefit-client.so, found by
# dpkg-shlibdeps (libsodium23, zlib1g, spdlog, ...); a robot project that
# builds against the package needs nothing more.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3 (>= 3.11), python3 (<< 3.12), python3-numpy")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${CMAKE_CURRENT_SOURCE_DIR}/deploy/debian/conffiles
    ${CMAKE_CURRENT_SOURCE_DIR}/deploy/debian/postinst)
set(CPACK_PRE_BUILD_SCRIPTS ${CMAKE_CURRENT_SOURCE_DIR}/cmake/deb-layout.cmake)
include(CPack)
