# The maps of sim/maps are built in (wirefit-sim --map office works from any directory).
file(GLOB WIREFIT_NOMAD_MAP_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/maps/*.map)
set(WIREFIT_NOMAD_MAPS "")
foreach(map ${WIREFIT_NOMAD_MAP_FILES})
  get_filename_component(map_name ${map} NAME_WE)
  file(READ ${map} map_text)
  string(APPEND WIREFIT_NOMAD_MAPS "    {\"${map_name}\", R\"wirefit_map(${map_text})wirefit_map\"},\n")
endforeach()
configure_file(nomad_maps.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/nomad_maps.cpp @ONLY)

wirefit_add_library(sim
  src/boat.cpp
  src/boat_protocol.cpp
  src/cartpole.cpp
  src/control_loop.cpp
  src/controllers.cpp
  src/delayed_plant.cpp
  src/hydra.cpp
  src/hydra_protocol.cpp
  src/nomad.cpp
  src/nomad_protocol.cpp
  src/pendulum.cpp
  src/episodes.cpp
  src/reacher.cpp
  src/mountain_car.cpp
  src/swingup.cpp
  src/nomad_world.cpp
  src/suite.cpp
  src/track1d.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/nomad_maps.cpp
)
target_include_directories(wirefit_sim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(wirefit_sim PUBLIC wirefit::common wirefit::client PRIVATE wirefit::link)

add_executable(wirefit-sim src/main.cpp src/options_run.cpp src/options_learner.cpp src/options_tasks.cpp
               src/runner.cpp src/summary.cpp)
target_link_libraries(wirefit-sim PRIVATE wirefit::sim wirefit_command_line wirefit_parameter_json nlohmann_json::nlohmann_json
                      wirefit_options)
install(TARGETS wirefit-sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY maps/ DESTINATION ${CMAKE_INSTALL_DATADIR}/wirefit/maps FILES_MATCHING PATTERN "*.map")
