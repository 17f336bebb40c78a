# The test suites, registered with ctest. Configured only with
# GRAINFLOW_BUILD_TESTS (the default); their libraries are found here, so the
# service builds without them.
find_package(doctest REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(valijson REQUIRED)

# The binaries sit in the build directory itself, where tools/test.sh, the
# docs and the scripts name them (build/test_store).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
set(src ${PROJECT_SOURCE_DIR})

add_executable(test_sim
  main.cpp
  test_params.cpp
  test_collision.cpp
  test_energy.cpp
  test_flow.cpp
  test_run.cpp
  test_checkpoint.cpp
  test_statistics.cpp
  test_forces.cpp
  test_dispatch.cpp
  test_sizes.cpp
  test_order.cpp)
target_link_libraries(test_sim PRIVATE grainflow_sim doctest::doctest)
add_test(NAME sim COMMAND test_sim)

add_executable(test_store main.cpp test_store.cpp)
target_link_libraries(test_store PRIVATE grainflow_store doctest::doctest)
add_test(NAME store COMMAND test_store)
# The same contract cases on a throw-away PostgreSQL server (tools/with_postgres.sh); the
# "sqlite" suite looks at SQLite's files and runs above only.
add_test(NAME store_postgres COMMAND bash ${src}/tools/with_postgres.sh $<TARGET_FILE:test_store> -tse=sqlite)
set_tests_properties(store_postgres PROPERTIES TIMEOUT 300 RESOURCE_LOCK postgres)
# Separate processes on one PostgreSQL: an API-only node and three workers through kill -9,
# SIGSTOP past the lease, and the database stopped for 10 s (tests/multi_node.py).
add_test(NAME multi_node COMMAND bash ${src}/tools/with_postgres.sh
         python3 ${src}/tests/multi_node.py $<TARGET_FILE:grainflow>)
set_tests_properties(multi_node PROPERTIES TIMEOUT 300 RESOURCE_LOCK postgres)

add_executable(test_api main.cpp test_api.cpp test_sweeps.cpp test_onsets.cpp)
target_link_libraries(test_api PRIVATE grainflow_server doctest::doctest)
add_test(NAME api COMMAND test_api)
# An onset study resumed after a restart, on a throw-away PostgreSQL server (the case above on SQLite).
add_test(NAME onsets_postgres COMMAND bash ${src}/tools/with_postgres.sh $<TARGET_FILE:test_api> -tc=*resumes*after*restart*)
set_tests_properties(onsets_postgres PROPERTIES TIMEOUT 300 RESOURCE_LOCK postgres)
add_test(NAME e2e COMMAND bash ${src}/tests/e2e.sh $<TARGET_FILE:grainflow>)
set_tests_properties(e2e PROPERTIES TIMEOUT 300)
# The README's `grainflow run` example prints every key the README names.
add_test(NAME readme COMMAND python3 ${src}/tests/readme_run.py $<TARGET_FILE:grainflow> ${src}/README.md)
set_tests_properties(readme PROPERTIES TIMEOUT 300)
add_test(NAME resume COMMAND python3 ${src}/tests/resume_after_kill.py $<TARGET_FILE:grainflow>)
set_tests_properties(resume PROPERTIES TIMEOUT 300)
add_test(NAME two_serves COMMAND python3 ${src}/tests/two_serves_sqlite.py $<TARGET_FILE:grainflow>)
set_tests_properties(two_serves PROPERTIES TIMEOUT 120)

add_executable(test_pictures main.cpp test_onset.cpp test_svg.cpp)
target_link_libraries(test_pictures PRIVATE grainflow_api doctest::doctest)
add_test(NAME pictures COMMAND test_pictures)

# Reliability: fault tests (a corrupt, read-only or locked database; a run that
# throws; the connection limits; the service behind nginx; the process killed).
add_executable(test_faults main.cpp test_faults.cpp)
target_link_libraries(test_faults PRIVATE grainflow_server doctest::doctest)
add_test(NAME faults COMMAND test_faults)
add_executable(test_connections main.cpp test_connections.cpp)
target_link_libraries(test_connections PRIVATE grainflow_server doctest::doctest)
add_test(NAME connections COMMAND test_connections)
set_tests_properties(connections PROPERTIES TIMEOUT 120)
add_test(NAME nginx_front COMMAND python3 ${src}/tests/nginx_front.py $<TARGET_FILE:grainflow>)
set_tests_properties(nginx_front PROPERTIES TIMEOUT 120)
add_test(NAME process_faults COMMAND python3 ${src}/tests/process_faults.py $<TARGET_FILE:grainflow>)
# Alone: its stop-deadline case times a run's periods, which other tests'
# load would change between the measurement and the stop.
set_tests_properties(process_faults PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)

# openapi.yaml against the routes, the served bodies (valijson, JSON Schema
# draft 7) and the parameter table.
add_executable(test_openapi main.cpp test_openapi.cpp)
target_link_libraries(test_openapi PRIVATE grainflow_server doctest::doctest yaml-cpp valijson)
target_compile_definitions(test_openapi PRIVATE GRAINFLOW_OPENAPI_FILE="${src}/openapi.yaml")
# GCC 12 warns of an overlapping memcpy in std::string::replace where
# valijson's JSON pointers inline it, for sizes no string has (GCC bug 105329).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(test_openapi PRIVATE -Wno-restrict)
endif()
add_test(NAME openapi COMMAND test_openapi)

# The file formats (api/formats.hpp): the writers on hand-made frames, and the
# served files read by LAMMPS, VTK, pandas and ASE (Debian's Python modules
# import under /usr/bin/python3 only).
add_executable(test_formats main.cpp test_formats.cpp)
target_link_libraries(test_formats PRIVATE grainflow_server doctest::doctest)
add_test(NAME formats_writers COMMAND test_formats)
add_test(NAME formats_readers COMMAND /usr/bin/python3 ${src}/tests/formats_readers.py $<TARGET_FILE:grainflow>)
set_tests_properties(formats_readers PROPERTIES TIMEOUT 300)
add_test(NAME cli_run COMMAND bash ${src}/tests/cli_run.sh $<TARGET_FILE:grainflow>)
