# libFuzzer targets, built with clang by build.sh apart from the main build
# (which may use g++), and run for a bounded time by run.sh.
find_program(PERIDYN_FUZZ_CLANGXX NAMES clang++ clang++-14)
if(NOT PERIDYN_FUZZ_CLANGXX)
  message(WARNING "clang++ not found: fuzz tests not registered (tools/bootstrap.sh test installs clang)")
  return()
endif()
set(PERIDYN_FUZZ_SECONDS 45 CACHE STRING "How long fuzz_case_loader_bounded fuzzes")
set(PERIDYN_FUZZ_HTTP_SECONDS 30 CACHE STRING "How long fuzz_http_request_bounded fuzzes")

add_test(NAME fuzz_case_loader_bounded
         COMMAND ${CMAKE_COMMAND} -E env PERIDYN_FUZZ_CXX=${PERIDYN_FUZZ_CLANGXX}
                 ${CMAKE_CURRENT_SOURCE_DIR}/run.sh ${CMAKE_CURRENT_BINARY_DIR}
                 fuzz_case_loader ${PERIDYN_FUZZ_SECONDS})
# Build (one compiler at a time, nine core sources with the sanitizers: 160 s in a fresh
# clone's CI run beside the other tests) + run; the fuzzer uses one core, so the test runs
# beside others on the other core.
set_tests_properties(fuzz_case_loader_bounded PROPERTIES TIMEOUT 480 LABELS fuzz COST 115)

add_test(NAME fuzz_http_request_bounded
         COMMAND ${CMAKE_COMMAND} -E env PERIDYN_FUZZ_CXX=${PERIDYN_FUZZ_CLANGXX}
                 ${CMAKE_CURRENT_SOURCE_DIR}/run.sh ${CMAKE_CURRENT_BINARY_DIR}
                 fuzz_http_request ${PERIDYN_FUZZ_HTTP_SECONDS})
# Build (about 40 s alone; longer beside the other tests) + run, on one core like the other.
set_tests_properties(fuzz_http_request_bounded PROPERTIES TIMEOUT 360 LABELS fuzz COST 75)
