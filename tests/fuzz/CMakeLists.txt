# libFuzzer targets for every reader (SARTOR_BUILD_FUZZERS=ON, clang only; see
# scripts/fuzz.sh). The whole build then carries -fsanitize=fuzzer-no-link,
# address,undefined, so use a build folder of its own.
add_library(sartor_fuzz_common STATIC fuzz_common.cpp)
target_include_directories(sartor_fuzz_common PUBLIC ${PROJECT_SOURCE_DIR})

set(SARTOR_FUZZ_SCAN_FORMATS ply obj stl xyz csv drc glb)
set(SARTOR_FUZZERS "")
foreach(fmt IN LISTS SARTOR_FUZZ_SCAN_FORMATS)
  add_executable(fuzz_${fmt} fuzz_read_scan.cpp)
  target_compile_definitions(fuzz_${fmt} PRIVATE SARTOR_FUZZ_EXT=".${fmt}")
  list(APPEND SARTOR_FUZZERS fuzz_${fmt})
endforeach()
add_executable(fuzz_measurements fuzz_measurements.cpp)
add_executable(fuzz_model fuzz_model.cpp)
list(APPEND SARTOR_FUZZERS fuzz_measurements fuzz_model)

foreach(f IN LISTS SARTOR_FUZZERS)
  target_link_libraries(${f} PRIVATE sartor_fuzz_common sartor_modeling)
  target_link_options(${f} PRIVATE -fsanitize=fuzzer)
endforeach()
add_custom_target(fuzzers DEPENDS ${SARTOR_FUZZERS})

# The generator of the mesh seeds (not a fuzzer; run by hand when the writers change).
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE sartor_modeling)
