find_package(GTest REQUIRED)
include(GoogleTest)

# The shared development data sits beside the repository; tests that need it skip
# when it is absent.
get_filename_component(SARTOR_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" ABSOLUTE)

add_library(sartor_test_helpers STATIC helpers.cpp)
target_include_directories(sartor_test_helpers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(sartor_test_helpers PUBLIC sartor_modeling GTest::gtest)
target_compile_definitions(sartor_test_helpers PUBLIC
  SARTOR_SHARED_DATA="${SARTOR_SHARED_DATA}"
  SARTOR_BINARY="$<TARGET_FILE:sartor>")

function(sartor_test name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE ${SARTOR_WARNINGS})
  target_link_libraries(${name} PRIVATE sartor_test_helpers sartor_modeling sartor_db
    sartor_surrogate GTest::gtest_main fmt::fmt nlohmann_json::nlohmann_json)
  add_dependencies(${name} sartor)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endfunction()

sartor_test(core_test
  modeling/core/cardinal_spline_test.cpp
  modeling/core/section_geometry_test.cpp
  modeling/core/topology_test.cpp
  modeling/core/catalogue_test.cpp
  modeling/core/feature_model_test.cpp)
sartor_test(io_test
  modeling/io/mesh_io_test.cpp
  modeling/io/read_scan_test.cpp
  modeling/io/model_io_test.cpp
  modeling/io/measurements_io_test.cpp)
sartor_test(body_test
  modeling/body/build_mesh_test.cpp
  modeling/body/measure_test.cpp
  modeling/body/check_mesh_test.cpp)
sartor_test(synth_test
  modeling/synth/population_test.cpp
  modeling/synth/synthesize_body_test.cpp
  modeling/synth/simulate_scan_test.cpp)
sartor_test(scan_test
  modeling/scan/normalize_frame_test.cpp
  modeling/scan/filter_noise_test.cpp
  modeling/scan/orient_test.cpp
  modeling/scan/process_scan_test.cpp)
sartor_test(db_test db/database_test.cpp)
sartor_test(surrogate_test surrogate/shape_space_test.cpp
  surrogate/surrogate_test.cpp surrogate/cli_surrogate_test.cpp)
sartor_test(cli_test cli/cli_test.cpp)
sartor_test(measure_cli_test cli/measure_test.cpp)
sartor_test(db_store_test db/store_test.cpp db/filter_test.cpp db/query_test.cpp db/ingest_test.cpp
  db/stream_test.cpp)
sartor_test(db_cli_test cli/db_cli_test.cpp)
sartor_test(garment_test
  modeling/garment/bspline_test.cpp
  modeling/garment/triangulate_test.cpp
  modeling/garment/flatten_test.cpp
  modeling/garment/make_garment_test.cpp
  modeling/garment/write_garment_test.cpp
  cli/garment_cli_test.cpp)
sartor_test(view_test cli/view_test.cpp)
sartor_test(bad_input_test cli/bad_input_test.cpp)
sartor_test(report_test report/report_test.cpp)
target_link_libraries(report_test PRIVATE sartor_report)
sartor_test(db_bad_input_test cli/db_bad_input_test.cpp)
# Kills and races real ingest processes (about a minute): label slow, left out of
# the sanitizer stage.
add_executable(crash_test cli/crash_test.cpp)
target_compile_options(crash_test PRIVATE ${SARTOR_WARNINGS})
target_link_libraries(crash_test PRIVATE sartor_test_helpers sartor_db GTest::gtest_main)
add_dependencies(crash_test sartor)
gtest_discover_tests(crash_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS slow)
# A 20-million-point scan through `sartor measure` (about a minute, 240 MB of
# disk): label slow as well.
add_executable(big_scan_test cli/big_scan_test.cpp)
target_compile_options(big_scan_test PRIVATE ${SARTOR_WARNINGS})
target_link_libraries(big_scan_test PRIVATE sartor_test_helpers sartor_modeling GTest::gtest_main)
add_dependencies(big_scan_test sartor)
gtest_discover_tests(big_scan_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 LABELS slow)
target_compile_definitions(view_test PRIVATE SARTOR_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_definitions(report_test PRIVATE SARTOR_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
target_compile_definitions(garment_test PRIVATE SARTOR_TEST_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

if(SARTOR_BUILD_BENCHMARKS)
  foreach(b bench_synth bench_scan_prep bench_scan bench_surrogate bench_db bench_garment)
    add_executable(${b} bench/${b}.cpp)
    target_compile_options(${b} PRIVATE ${SARTOR_WARNINGS})
    target_link_libraries(${b} PRIVATE sartor_modeling sartor_db sartor_surrogate fmt::fmt
      nlohmann_json::nlohmann_json Threads::Threads)
    target_compile_definitions(${b} PRIVATE SARTOR_SHARED_DATA="${SARTOR_SHARED_DATA}")
  endforeach()
  target_compile_definitions(bench_scan PRIVATE SARTOR_BENCH_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/bench")
endif()

# Install this build into a temporary prefix and build and run a consumer project
# against it (find_package(sartor), sartor::modeling). About 15-30 s; label
# "install", so `ctest -LE install` leaves it out.
set(sartor_consumer_args -G "${CMAKE_GENERATOR}" -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER})
if(CMAKE_MAKE_PROGRAM)
  list(APPEND sartor_consumer_args -DCMAKE_MAKE_PROGRAM=${CMAKE_MAKE_PROGRAM})
endif()
if(SARTOR_SANITIZE)
  list(APPEND sartor_consumer_args "-DCMAKE_CXX_FLAGS=-fsanitize=address,undefined"
       "-DCMAKE_EXE_LINKER_FLAGS=-fsanitize=address,undefined")
endif()
add_test(NAME install_consumer
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.sh
          ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/install/consumer
          ${sartor_consumer_args})
set_tests_properties(install_consumer PROPERTIES LABELS install TIMEOUT 180
  ENVIRONMENT "CMAKE=${CMAKE_COMMAND}")
