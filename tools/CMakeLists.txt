add_executable(wirefit-inspect inspect.cpp)
target_link_libraries(wirefit-inspect PRIVATE wirefit::proto wirefit_command_line wirefit_parameter_json
                      nlohmann_json::nlohmann_json wirefit_options)
install(TARGETS wirefit-inspect RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
