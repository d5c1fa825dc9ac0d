# Parser fuzzing (issue 10): targets.cpp holds one entry point per input parser.
# - omniloc_fuzz: seeded mutation driver (any compiler); ctest runs a short fixed-seed slice
#   of every target, scripts/fuzz.sh a long run (>= 10^6 inputs each).
# - OMNILOC_LIBFUZZER=ON (clang only): one libFuzzer binary fuzz_<target> per target.
add_library(omniloc_fuzz_targets STATIC targets.cpp)
target_link_libraries(omniloc_fuzz_targets PUBLIC omniloc::data omniloc::odometry omniloc::vision omniloc::sim
                      omniloc::live PRIVATE spdlog::spdlog)
omniloc_warnings(omniloc_fuzz_targets)

set(OMNILOC_FUZZ_TARGETS encoders frames tum platform camera calib optiodom_run optiodom_meta live_line
    floor_points sim_config)
set(OMNILOC_FUZZ_SLICE_RUNS 3000 CACHE STRING "Mutated inputs per target in the ctest fuzz slice")

if(OMNILOC_LIBFUZZER)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "OMNILOC_LIBFUZZER needs clang (-fsanitize=fuzzer)")
  endif()
  foreach(t ${OMNILOC_FUZZ_TARGETS})
    add_executable(fuzz_${t} libfuzzer_entry.cpp)
    target_compile_definitions(fuzz_${t} PRIVATE OMNILOC_FUZZ_TARGET="${t}")
    target_compile_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(fuzz_${t} PRIVATE omniloc_fuzz_targets)
    omniloc_warnings(fuzz_${t})
  endforeach()
else()
  add_executable(omniloc_fuzz fuzz_main.cpp)
  target_link_libraries(omniloc_fuzz PRIVATE omniloc_fuzz_targets)
  omniloc_warnings(omniloc_fuzz)
  foreach(t ${OMNILOC_FUZZ_TARGETS})
    add_test(NAME fuzz.${t} COMMAND omniloc_fuzz ${t} --corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t}
             --runs ${OMNILOC_FUZZ_SLICE_RUNS} --seed 1)
    set_tests_properties(fuzz.${t} PROPERTIES LABELS fuzz TIMEOUT 300)
  endforeach()
endif()
