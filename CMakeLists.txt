cmake_minimum_required(VERSION 3.25)
project(grainflow VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)

# A portable x86-64 binary by default, as Debian ships: the hot loops of a
# step pick AVX2 or AVX-512 at run time (sim/dispatch.hpp,
# docs/performance.md). -DGRAINFLOW_NATIVE=ON compiles everything for the
# CPU of the building machine instead (-march=native; valgrind 3.19 cannot
# run it on an AVX-512 machine). -ffp-contract=off keeps every
# floating-point operation as written (no fused multiply-add), so that all
# variants and both builds compute each force and each step with the same
# roundings.
option(GRAINFLOW_NATIVE "Compile for the CPU of the building machine (-march=native)" OFF)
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

# The service needs these alone; the tests' own libraries are found in
# tests/CMakeLists.txt, only when they are built.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL REQUIRED)  # libpq (Debian libpq-dev)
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
  sim/statistics.cpp
  sim/order.cpp)
# GCC 12's AVX-512 intrinsics (_mm512_sqrt_pd, _mm512_setr_pd, ...) start
# from an undefined vector and trip -Wmaybe-uninitialized where they are
# inlined (GCC bug 105593): the contact pass's AVX-512 variant.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  set_source_files_properties(sim/contact.cpp PROPERTIES COMPILE_OPTIONS -Wno-maybe-uninitialized)
endif()
target_include_directories(grainflow_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(grainflow_sim PUBLIC Eigen3::Eigen)
# Eigen's arrays (the particles' x, y, v, a) on 64-byte boundaries, a cache
# line: the portable build's default is SSE2's 16, and then three in four of
# the AVX-512 variants' loads and stores of 64 bytes straddled two lines
# (docs/performance.md). Every translation unit must agree, as Eigen frees
# what it allocates by this setting: PUBLIC, so that whatever links the
# core (the one way to Eigen here) gets it too; sim/particles.hpp checks.
target_compile_definitions(grainflow_sim PUBLIC EIGEN_MAX_ALIGN_BYTES=64)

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

# server: cpp-httplib, the worker threads, metrics. openapi.yaml and every
# file under web/ are compiled in; a file added to web/ is served at its path
# (server/http_server.hpp, WebFile) with the media type of its suffix.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/openapi.yaml GRAINFLOW_OPENAPI_YAML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS openapi.yaml)
file(GLOB_RECURSE web_files CONFIGURE_DEPENDS RELATIVE ${CMAKE_CURRENT_SOURCE_DIR}/web
     ${CMAKE_CURRENT_SOURCE_DIR}/web/*)
list(SORT web_files)
set(GRAINFLOW_WEB_FILES "")
foreach(web_file IN LISTS web_files)
  if(web_file MATCHES "(^|/)\\.")  # an editor's or a tool's hidden file
    continue()
  endif()
  if(web_file MATCHES "\\.html$")
    set(web_type "text/html; charset=utf-8")
  elseif(web_file MATCHES "\\.js$")
    set(web_type "text/javascript; charset=utf-8")
  elseif(web_file MATCHES "\\.css$")
    set(web_type "text/css; charset=utf-8")
  else()
    message(FATAL_ERROR "web/${web_file}: no media type for this suffix (add one in CMakeLists.txt)")
  endif()
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/web/${web_file} web_body)
  string(FIND "${web_body}" ")web_file\"" web_clash)
  if(NOT web_clash EQUAL -1)
    message(FATAL_ERROR "web/${web_file} holds the raw string delimiter )web_file\" of server/web_assets.cpp.in")
  endif()
  if(web_file STREQUAL "index.html")
    set(web_path "/")
  else()
    set(web_path "/${web_file}")
  endif()
  string(APPEND GRAINFLOW_WEB_FILES "      {\"${web_path}\", \"${web_type}\", R\"web_file(${web_body})web_file\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS web/${web_file})
endforeach()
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

# performance (docs/performance.md): the threads of the DEM core, sqrt() as
# one instruction (errno is never read), the benchmark.
target_link_libraries(grainflow_sim PUBLIC Threads::Threads)
target_compile_options(grainflow_sim PRIVATE -fno-math-errno)
target_sources(grainflow_sim PRIVATE sim/dispatch.cpp)
add_executable(grainflow_bench bench/grainflow_bench.cpp)
target_link_libraries(grainflow_bench PRIVATE grainflow_sim)
# The arithmetic of a step on contiguous arrays against grainflow's steps (docs/performance.md, "The limit").
add_executable(compute_limit bench/compute_limit.cpp)
target_link_libraries(compute_limit PRIVATE grainflow_sim)
target_compile_options(compute_limit PRIVATE -fno-math-errno)
# The figures docs/model.md and the README quote, printed as their tables.
add_executable(doc_figures bench/doc_figures.cpp)
target_link_libraries(doc_figures PRIVATE grainflow_sim)
# The job store's claims + finishes per second on SQLite and PostgreSQL (bench/queue_throughput.sh).
add_executable(queue_throughput bench/queue_throughput.cpp)
target_link_libraries(queue_throughput PRIVATE grainflow_store Threads::Threads)

# The libFuzzer targets of the GRAINFLOW_FUZZ build (fuzz/run.sh).
if(GRAINFLOW_FUZZ)
  foreach(fuzz_target fuzz_params fuzz_create fuzz_route)
    add_executable(${fuzz_target} fuzz/${fuzz_target}.cpp)
    target_link_libraries(${fuzz_target} PRIVATE grainflow_server)
    target_link_options(${fuzz_target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()

# The test suites (tests/CMakeLists.txt), with doctest, yaml-cpp and valijson.
option(GRAINFLOW_BUILD_TESTS "Build the tests and register them with ctest (needs doctest, yaml-cpp, valijson)" ON)
if(GRAINFLOW_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
