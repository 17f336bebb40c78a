cmake_minimum_required(VERSION 3.25)
project(grainflow VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-Wall -Wextra)

option(GRAINFLOW_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
if(GRAINFLOW_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(SQLite3 REQUIRED)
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
  sim/thread_pool.cpp)
target_include_directories(grainflow_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(grainflow_sim PUBLIC Eigen3::Eigen)

# store: SQLite persistence of jobs, results, flow fields and snapshots.
add_library(grainflow_store
  store/sqlite.cpp
  store/job_store.cpp)
target_include_directories(grainflow_store PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(grainflow_store PUBLIC SQLite::SQLite3)

# api: JSON codecs and the HTTP routes.
add_library(grainflow_api api/json_codec.cpp)
target_include_directories(grainflow_api PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(grainflow_api PUBLIC grainflow_sim nlohmann_json::nlohmann_json)

add_executable(grainflow cli/main.cpp)
target_link_libraries(grainflow PRIVATE grainflow_api)

enable_testing()
add_executable(test_sim
  tests/main.cpp
  tests/test_params.cpp
  tests/test_collision.cpp
  tests/test_energy.cpp
  tests/test_flow.cpp
  tests/test_run.cpp)
target_link_libraries(test_sim PRIVATE grainflow_sim doctest::doctest)
add_test(NAME sim COMMAND test_sim)

add_executable(test_store tests/main.cpp tests/test_store.cpp)
target_link_libraries(test_store PRIVATE grainflow_store doctest::doctest)
add_test(NAME store COMMAND test_store)

# performance (docs/performance.md): the threads of the DEM core, sqrt() as
# one instruction (errno is never read), the benchmark, the force tests.
target_link_libraries(grainflow_sim PUBLIC Threads::Threads)
target_compile_options(grainflow_sim PRIVATE -fno-math-errno)
add_executable(grainflow_bench bench/grainflow_bench.cpp)
target_link_libraries(grainflow_bench PRIVATE grainflow_sim)
target_sources(test_sim PRIVATE tests/test_forces.cpp)
