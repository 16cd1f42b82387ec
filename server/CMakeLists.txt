# peridynd: the HTTP service. Links core only through its public headers.
find_package(Boost 1.74 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(Threads REQUIRED)

add_library(peridyn_server STATIC
  sqlite.cpp
  migrations.cpp
  store.cpp
  auth.cpp
  problem.cpp
  response_cache.cpp
  router.cpp
  http_listener.cpp
  http_session.cpp
  sse_stream.cpp
  event_hub.cpp
  job_queue.cpp
  job_worker.cpp
  job_reporter.cpp
  job_folder.cpp
  executor.cpp
  thread_executor.cpp
  process_executor.cpp
  snapshot_codec.cpp
  api_common.cpp
  api_cases.cpp
  api_jobs.cpp
  api_results.cpp
  api_system.cpp
  api_studies.cpp
  study_service.cpp
  metrics.cpp
  static_files.cpp
  slurm_answers.cpp
  slurm_commands.cpp
  slurm_config.cpp
  slurm_executor.cpp
  slurm_script.cpp
  server.cpp)
target_include_directories(peridyn_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(peridyn_server PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW
                                                 PERIDYN_VERSION="${PROJECT_VERSION}"
                                          PRIVATE PERIDYN_DEFAULT_STUDY_CASES_DIR="${PERIDYN_PROTO_DIR}/cases")
target_link_libraries(peridyn_server PUBLIC peridyn::core peridyn::study Boost::boost SQLite::SQLite3
                                            OpenSSL::Crypto Threads::Threads
                                            nlohmann_json::nlohmann_json)

add_executable(peridynd main.cpp)
target_link_libraries(peridynd PRIVATE peridyn_server)
