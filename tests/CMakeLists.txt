find_package(GTest REQUIRED)
include(GoogleTest)

# Where tests find the data files they are pinned by.
set(PERIDYN_TEST_DEFINES
    PERIDYN_PROTO_DIR="${PERIDYN_PROTO_DIR}"
    PERIDYN_WEB_DIR="${PERIDYN_WEB_DIR}"
    PERIDYN_CLI="$<TARGET_FILE:peridyn>")

add_subdirectory(core)
add_subdirectory(cli)
add_subdirectory(reproduce)
add_subdirectory(study)
add_subdirectory(docs)
if(PERIDYN_HAVE_MPI AND MPIEXEC_EXECUTABLE)
  add_subdirectory(mpi)
endif()
if(PERIDYN_BUILD_SERVER AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(server)
endif()
add_subdirectory(python)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/CMakeLists.txt)
  add_subdirectory(e2e)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/deploy/CMakeLists.txt)
  add_subdirectory(deploy)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/slurm/CMakeLists.txt)
  add_subdirectory(slurm)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/CMakeLists.txt)
  add_subdirectory(fuzz)
endif()
