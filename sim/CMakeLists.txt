add_library(wirefit_sim
  src/boat.cpp
  src/boat_protocol.cpp
  src/controllers.cpp
)
add_library(wirefit::sim ALIAS wirefit_sim)
set_target_properties(wirefit_sim PROPERTIES EXPORT_NAME sim OUTPUT_NAME wirefit-sim)
target_include_directories(wirefit_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(wirefit_sim PUBLIC wirefit::common PRIVATE $<BUILD_INTERFACE:wirefit_options>)

add_executable(wirefit-sim src/main.cpp)
target_link_libraries(wirefit-sim PRIVATE wirefit::sim CLI11::CLI11 nlohmann_json::nlohmann_json
                      wirefit_options)
install(TARGETS wirefit-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
