# `peridyn reproduce --quick` on the mode-I and in-plane tearing cases (the literal
# variant on tear-z-dy0), then
# checks of what it wrote: the files and columns scripts rely on, and the
# validation properties the quasi-static model must show.
set(reproduce_out ${CMAKE_CURRENT_BINARY_DIR}/quick)
add_test(NAME reproduce_quick_run
         COMMAND $<TARGET_FILE:peridyn> reproduce --quick --threads 1 --jobs 2 --out ${reproduce_out}
                 --only scb-mode1,tear-x-dy0,tear-x-dy1,tear-x-dy2,tear-x-dy3,tear-z-dy0,tear-z-confined
                 --rate-study 30000 --thickness-study --variants literal --variant-only tear-z-dy0)
set_tests_properties(reproduce_quick_run PROPERTIES FIXTURES_SETUP reproduce_quick TIMEOUT 1500)

add_executable(peridyn_reproduce_tests test_reproduce_quick.cpp)
target_link_libraries(peridyn_reproduce_tests PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(peridyn_reproduce_tests PRIVATE REPRODUCE_OUT="${reproduce_out}")
add_test(NAME reproduce_quick_checks COMMAND peridyn_reproduce_tests)
set_tests_properties(reproduce_quick_checks PROPERTIES FIXTURES_REQUIRED reproduce_quick)
