if(WIREFIT_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(wirefit-bench bench_main.cpp transport_bench.cpp)
  target_link_libraries(wirefit-bench PRIVATE wirefit::client wirefit::server wirefit::link wirefit_link_dds wirefit::sim benchmark::benchmark Boost::headers spdlog::spdlog
                        nlohmann_json::nlohmann_json CLI11::CLI11 wirefit_options)
  install(TARGETS wirefit-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  # A short run proves the harness works; the figures come from full runs (docs/BENCHMARKS.md).
  add_test(NAME bench.smoke COMMAND wirefit-bench --json --runs 1 --replays 20000 --acts 20000 --lockstep-targets 2 --transport
           --ingest-rate 50000 --ingest-seconds 0.2 --propagation-samples 20 --loop-seconds 0.5)
  set_tests_properties(bench.smoke PROPERTIES LABELS programs PASS_REGULAR_EXPRESSION "\"lockstep\".*\"modern_kernel\".*\"fraction_of_fp32_peak\".*\"think_per_second\".*\"loop\"")
endif()
