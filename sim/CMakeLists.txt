wirefit_add_library(sim
  src/boat.cpp
  src/boat_protocol.cpp
  src/cartpole.cpp
  src/control_loop.cpp
  src/controllers.cpp
  src/delayed_plant.cpp
  src/suite.cpp
  src/track1d.cpp
)
target_link_libraries(wirefit_sim PUBLIC wirefit::common wirefit::client)

add_executable(wirefit-sim src/main.cpp)
target_link_libraries(wirefit-sim PRIVATE wirefit::sim wirefit_command_line nlohmann_json::nlohmann_json
                      wirefit_options)
install(TARGETS wirefit-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
