wirefit_add_library(server
  src/core.cpp
  src/metrics_table.cpp
  src/session_registry.cpp
  src/usable_memory.cpp
  src/store.cpp
  src/think_scheduler.cpp
  src/dashboard.cpp
  src/disk.cpp
  src/experience_log.cpp
  src/http.cpp
  src/server.cpp
  src/listener.cpp
  src/listener_hello.cpp
  src/listener_status.cpp
  src/client_table.cpp
  src/cookies.cpp
  src/population.cpp
)
target_link_libraries(wirefit_server
  PUBLIC wirefit::common wirefit::proto
  PRIVATE wirefit::client wirefit_link_open wirefit::link wirefit_link_dds wirefit::dds Boost::headers spdlog::spdlog nlohmann_json::nlohmann_json $<BUILD_INTERFACE:wirefit_parameter_json>)
target_include_directories(wirefit_server PRIVATE src)

add_executable(wirefit-server src/main.cpp src/server_cli.cpp)
target_link_libraries(wirefit-server PRIVATE wirefit::server wirefit_command_line spdlog::spdlog
                      $<BUILD_INTERFACE:wirefit_options>)

add_executable(wirefit-keygen src/keygen.cpp)
target_link_libraries(wirefit-keygen PRIVATE wirefit::proto wirefit_command_line $<BUILD_INTERFACE:wirefit_options>)
