# peridyn run under mpirun (started by the tests themselves, on this machine) against
# the same run on one process, and a rank killed mid-run.
find_program(PERIDYN_TEST_PYTHON NAMES python3 HINTS /usr/bin)
add_test(NAME mpi_equal_results
         COMMAND ${PERIDYN_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/mpi_equal_results.py
                 --peridyn $<TARGET_FILE:peridyn> --mpirun ${MPIEXEC_EXECUTABLE} --proto ${PERIDYN_PROTO_DIR})
set_tests_properties(mpi_equal_results PROPERTIES TIMEOUT 1800)
add_test(NAME mpi_rank_death
         COMMAND ${PERIDYN_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/mpi_rank_death.py
                 --peridyn $<TARGET_FILE:peridyn> --mpirun ${MPIEXEC_EXECUTABLE} --proto ${PERIDYN_PROTO_DIR})
set_tests_properties(mpi_rank_death PROPERTIES TIMEOUT 300)
add_test(NAME mpi_checkpoint_resume
         COMMAND ${PERIDYN_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/mpi_checkpoint_resume.py
                 --peridyn $<TARGET_FILE:peridyn> --mpirun ${MPIEXEC_EXECUTABLE} --proto ${PERIDYN_PROTO_DIR})
set_tests_properties(mpi_checkpoint_resume PROPERTIES TIMEOUT 600)
add_test(NAME mpi_implicit_equal
         COMMAND ${PERIDYN_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/mpi_implicit_equal.py
                 --peridyn $<TARGET_FILE:peridyn> --mpirun ${MPIEXEC_EXECUTABLE} --proto ${PERIDYN_PROTO_DIR})
set_tests_properties(mpi_implicit_equal PROPERTIES TIMEOUT 300 PROCESSORS 2)
