# libFuzzer targets (the fuzz preset: clang, address and undefined-behaviour
# sanitizers): the datagram decoder, the snapshot decoder, the reassembler,
# the experience-log reader and HTTP request handling. Each runs as a test for
# WIREFIT_FUZZ_SECONDS from its seed corpus (corpus/<target>, in the repo);
# what it finds goes to the build tree, never into the seeds.
set(WIREFIT_FUZZ_SECONDS 20 CACHE STRING "seconds each fuzz test runs")
set(targets datagram snapshot assembler experience_log http)
foreach(t IN LISTS targets)
  add_executable(fuzz-${t} ${t}_fuzz.cpp)
  target_link_libraries(fuzz-${t} PRIVATE wirefit::server wirefit::proto wirefit::common wirefit_options)
  target_link_options(fuzz-${t} PRIVATE -fsanitize=fuzzer)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/found/${t})
  add_test(NAME fuzz.${t}
           COMMAND fuzz-${t} -max_total_time=${WIREFIT_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048
                   -print_final_stats=1 ${CMAKE_CURRENT_BINARY_DIR}/found/${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  set_tests_properties(fuzz.${t} PROPERTIES TIMEOUT 300)
  list(APPEND fuzzers fuzz-${t})
endforeach()
add_custom_target(fuzzers DEPENDS ${fuzzers})
