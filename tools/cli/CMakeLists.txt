find_package(CLI11 REQUIRED)
add_executable(peridyn main.cpp run_command.cpp reproduce_command.cpp local_runner.cpp validate_command.cpp progress_bar.cpp
                       events_file.cpp)
target_link_libraries(peridyn PRIVATE peridyn::core peridyn::study CLI11::CLI11)
