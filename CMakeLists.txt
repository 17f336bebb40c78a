cmake_minimum_required(VERSION 3.25)
project(grainflow VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)

# Code for the CPU of the machine that builds it, much as GROMACS picks the
# building machine's SIMD by default (docs/performance.md): with AVX the DEM
# step runs about 20% faster on this project's machines. Configure with
# -DGRAINFLOW_NATIVE=OFF for a binary that runs on any x86-64, or to profile
# under valgrind (3.19 knows no AVX-512). -ffp-contract=off keeps every
# floating-point operation as written (no fused multiply-add), so both builds
# compute each force and each step with the same roundings.
option(GRAINFLOW_NATIVE "Compile for the CPU of the building machine (-march=native)" ON)
if(GRAINFLOW_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native GRAINFLOW_HAS_MARCH_NATIVE)
  if(GRAINFLOW_HAS_MARCH_NATIVE)
    add_compile_options(-march=native)
    # GCC 12's own AVX-512 headers trip -Wmaybe-uninitialized wherever Eigen
    # inlines a reduction (GCC bug 105593).
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
      add_compile_options(-Wno-maybe-uninitialized)
    endif()
  endif()
endif()
add_compile_options(-ffp-contract=off)

option(GRAINFLOW_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
if(GRAINFLOW_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Reliability builds (docs/reliability.md), each in a build directory of its own.
# GRAINFLOW_FUZZ: the libFuzzer targets in fuzz/ (clang only); every library is
# instrumented for coverage, AddressSanitizer and UBSan.
# GRAINFLOW_TSAN: ThreadSanitizer, for the queue and worker tests (test_store, test_api).
option(GRAINFLOW_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)
option(GRAINFLOW_TSAN "Build with ThreadSanitizer" OFF)
if(GRAINFLOW_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "GRAINFLOW_FUZZ needs clang: configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(GRAINFLOW_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL REQUIRED)  # libpq (Debian libpq-dev)
find_package(doctest REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# sim: the DEM core. Eigen and the standard library only.
add_library(grainflow_sim
  sim/params.cpp
  sim/system.cpp
  sim/vessel.cpp
  sim/contact.cpp
  sim/neighbor_list.cpp
  sim/integrator.cpp
  sim/flow.cpp
  sim/surface.cpp
  sim/run.cpp
  sim/onset.cpp
  sim/onset_study.cpp
  sim/thread_pool.cpp
  sim/checkpoint.cpp
  sim/statistics.cpp)
target_include_directories(grainflow_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(grainflow_sim PUBLIC Eigen3::Eigen)

# store: persistence of jobs, results, flow fields and snapshots, and the queue's leases, on
# SQLite (a file) or PostgreSQL (a server, through libpq).
add_library(grainflow_store
  store/database.cpp
  store/sqlite.cpp
  store/postgres.cpp
  store/job_store.cpp)
target_include_directories(grainflow_store PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(grainflow_store PUBLIC SQLite::SQLite3 PostgreSQL::PostgreSQL)

# api: JSON codecs, the job routes free of HTTP, and the job runner.
add_library(grainflow_api
  api/json_codec.cpp
  api/svg.cpp
  api/problem.cpp
  api/jobs.cpp
  api/job_runner.cpp
  api/sweeps.cpp
  api/onsets.cpp
  api/formats.cpp
  api/downloads.cpp)
target_include_directories(grainflow_api PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(grainflow_api PUBLIC grainflow_sim grainflow_store nlohmann_json::nlohmann_json)

# server: cpp-httplib, the worker threads, metrics. openapi.yaml and the web
# page are compiled in.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/openapi.yaml GRAINFLOW_OPENAPI_YAML)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html GRAINFLOW_WEB_INDEX_HTML)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/web/app.js GRAINFLOW_WEB_APP_JS)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/web/style.css GRAINFLOW_WEB_STYLE_CSS)
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/web/views/onsets.js GRAINFLOW_WEB_VIEWS_ONSETS_JS)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  openapi.yaml web/index.html web/app.js web/style.css web/views/onsets.js)
configure_file(server/openapi_yaml.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/openapi_yaml.cpp @ONLY)
configure_file(server/web_assets.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp @ONLY)
add_library(grainflow_server
  server/http_server.cpp
  server/routes.cpp
  server/job_queue.cpp
  server/metrics.cpp
  server/log.cpp
  server/connection_pool.cpp
  server/request_guard.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/openapi_yaml.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/web_assets.cpp)
target_include_directories(grainflow_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(grainflow_server PUBLIC grainflow_api PkgConfig::HTTPLIB Threads::Threads)

add_executable(grainflow cli/main.cpp cli/serve.cpp cli/progress.cpp)
target_link_libraries(grainflow PRIVATE grainflow_server)

enable_testing()
add_executable(test_sim
  tests/main.cpp
  tests/test_params.cpp
  tests/test_collision.cpp
  tests/test_energy.cpp
  tests/test_flow.cpp
  tests/test_run.cpp
  tests/test_checkpoint.cpp
  tests/test_statistics.cpp)
target_link_libraries(test_sim PRIVATE grainflow_sim doctest::doctest)
add_test(NAME sim COMMAND test_sim)

add_executable(test_store tests/main.cpp tests/test_store.cpp)
target_link_libraries(test_store PRIVATE grainflow_store doctest::doctest)
add_test(NAME store COMMAND test_store)
# The same contract cases on a throw-away PostgreSQL server (tools/with_postgres.sh); the
# "sqlite" suite looks at SQLite's files and runs above only.
add_test(NAME store_postgres COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/with_postgres.sh
         $<TARGET_FILE:test_store> -tse=sqlite)
set_tests_properties(store_postgres PROPERTIES TIMEOUT 300 RESOURCE_LOCK postgres)
# Separate processes on one PostgreSQL: an API-only node and three workers through kill -9,
# SIGSTOP past the lease, and the database stopped for 10 s (tests/multi_node.py).
add_test(NAME multi_node COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/with_postgres.sh
         python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/multi_node.py $<TARGET_FILE:grainflow>)
set_tests_properties(multi_node PROPERTIES TIMEOUT 300 RESOURCE_LOCK postgres)

add_executable(test_api tests/main.cpp tests/test_api.cpp tests/test_sweeps.cpp tests/test_onsets.cpp)
target_link_libraries(test_api PRIVATE grainflow_server doctest::doctest)
add_test(NAME api COMMAND test_api)
# An onset study resumed after a restart, on a throw-away PostgreSQL server (the case above on SQLite).
add_test(NAME onsets_postgres COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/with_postgres.sh
         $<TARGET_FILE:test_api> -tc=*resumes*after*restart*)
set_tests_properties(onsets_postgres PROPERTIES TIMEOUT 300 RESOURCE_LOCK postgres)
add_test(NAME e2e COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/e2e.sh $<TARGET_FILE:grainflow>)
set_tests_properties(e2e PROPERTIES TIMEOUT 300)
# The README's `grainflow run` example prints every key the README names.
add_test(NAME readme COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/readme_run.py $<TARGET_FILE:grainflow>
                             ${CMAKE_CURRENT_SOURCE_DIR}/README.md)
set_tests_properties(readme PROPERTIES TIMEOUT 300)
add_test(NAME resume COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/resume_after_kill.py $<TARGET_FILE:grainflow>)
set_tests_properties(resume PROPERTIES TIMEOUT 300)
add_test(NAME two_serves COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/two_serves_sqlite.py $<TARGET_FILE:grainflow>)
set_tests_properties(two_serves PROPERTIES TIMEOUT 120)

# performance (docs/performance.md): the threads of the DEM core, sqrt() as
# one instruction (errno is never read), the benchmark, the force tests.
target_link_libraries(grainflow_sim PUBLIC Threads::Threads)
target_compile_options(grainflow_sim PRIVATE -fno-math-errno)
add_executable(grainflow_bench bench/grainflow_bench.cpp)
target_link_libraries(grainflow_bench PRIVATE grainflow_sim)
# The figures docs/model.md and the README quote, printed as their tables.
add_executable(doc_figures bench/doc_figures.cpp)
target_link_libraries(doc_figures PRIVATE grainflow_sim)
# The job store's claims + finishes per second on SQLite and PostgreSQL (bench/queue_throughput.sh).
add_executable(queue_throughput bench/queue_throughput.cpp)
target_link_libraries(queue_throughput PRIVATE grainflow_store Threads::Threads)
target_sources(test_sim PRIVATE tests/test_forces.cpp)

add_executable(test_pictures tests/main.cpp tests/test_onset.cpp tests/test_svg.cpp)
target_link_libraries(test_pictures PRIVATE grainflow_api doctest::doctest)
add_test(NAME pictures COMMAND test_pictures)

# Reliability: fault tests (a corrupt, read-only or locked database; a run that
# throws), and the libFuzzer targets of the GRAINFLOW_FUZZ build (fuzz/run.sh).
add_executable(test_faults tests/main.cpp tests/test_faults.cpp)
target_link_libraries(test_faults PRIVATE grainflow_server doctest::doctest)
add_test(NAME faults COMMAND test_faults)
add_executable(test_connections tests/main.cpp tests/test_connections.cpp)
target_link_libraries(test_connections PRIVATE grainflow_server doctest::doctest)
add_test(NAME connections COMMAND test_connections)
set_tests_properties(connections PROPERTIES TIMEOUT 120)
add_test(NAME nginx_front COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/nginx_front.py $<TARGET_FILE:grainflow>)
set_tests_properties(nginx_front PROPERTIES TIMEOUT 120)
add_test(NAME process_faults COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/process_faults.py $<TARGET_FILE:grainflow>)
# Alone: its stop-deadline case times a run's periods, which other tests'
# load would change between the measurement and the stop.
set_tests_properties(process_faults PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
if(GRAINFLOW_FUZZ)
  foreach(fuzz_target fuzz_params fuzz_create fuzz_route)
    add_executable(${fuzz_target} fuzz/${fuzz_target}.cpp)
    target_link_libraries(${fuzz_target} PRIVATE grainflow_server)
    target_link_options(${fuzz_target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# openapi.yaml against the routes, the served bodies and the parameter table.
find_package(yaml-cpp REQUIRED)
add_executable(test_openapi tests/main.cpp tests/test_openapi.cpp)
target_link_libraries(test_openapi PRIVATE grainflow_server doctest::doctest yaml-cpp)
target_compile_definitions(test_openapi PRIVATE GRAINFLOW_OPENAPI_FILE="${CMAKE_CURRENT_SOURCE_DIR}/openapi.yaml")
add_test(NAME openapi COMMAND test_openapi)

# The file formats (api/formats.hpp): the writers on hand-made frames, and the
# served files read by LAMMPS, VTK, pandas and ASE (Debian's Python modules
# import under /usr/bin/python3 only).
add_executable(test_formats tests/main.cpp tests/test_formats.cpp)
target_link_libraries(test_formats PRIVATE grainflow_server doctest::doctest)
add_test(NAME formats_writers COMMAND test_formats)
add_test(NAME formats_readers COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tests/formats_readers.py $<TARGET_FILE:grainflow>)
set_tests_properties(formats_readers PROPERTIES TIMEOUT 300)
add_test(NAME cli_run COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/cli_run.sh $<TARGET_FILE:grainflow>)
