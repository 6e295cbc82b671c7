# libFuzzer harnesses on the robot's receive path (docs/fuzzing.md), built with clang's
# -fsanitize=fuzzer,address,undefined when RINGLEADER_FUZZ is ON (the `fuzz` preset).
#
# Per target two ctest entries: fuzz_<t>_seeds runs the harness once over each file of
# tests/fuzz/corpus/<t>/ (a regression test of the committed inputs), fuzz_<t> then fuzzes for
# RINGLEADER_FUZZ_SECONDS from that corpus with a fixed -seed. The committed corpus is only read:
# libFuzzer writes what it finds to <build>/fuzz/work/<t> (emptied before each run) and a crash,
# leak or timeout input to <build>/fuzz/artifacts/. Any sanitizer report fails the test
# (-fno-sanitize-recover=all: UBSan aborts, libFuzzer exits non-zero).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "RINGLEADER_FUZZ needs clang with libFuzzer (CMAKE_CXX_COMPILER=clang++, "
                      "Debian: clang and libclang-rt-<version>-dev); got ${CMAKE_CXX_COMPILER_ID}")
endif()

set(RINGLEADER_FUZZ_SECONDS 20 CACHE STRING "Seconds each fuzz_<target> ctest entry fuzzes")
set(RINGLEADER_FUZZ_SEED 1 CACHE STRING "libFuzzer -seed= of the ctest runs")
set(RINGLEADER_FUZZ_RSS_MB 1024 CACHE STRING "libFuzzer -rss_limit_mb= of the ctest runs")
set(RL_FUZZ_SAN -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all
                -fno-omit-frame-pointer)
set(RL_CORPUS ${PROJECT_SOURCE_DIR}/tests/fuzz/corpus)

function(ringleader_fuzz_target name max_len)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ringleader::core)
  target_compile_options(fuzz_${name} PRIVATE ${RL_FUZZ_SAN} -g -Wall -Wextra -Wpedantic -Werror)
  target_link_options(fuzz_${name} PRIVATE ${RL_FUZZ_SAN})
  set(common -DFUZZER=$<TARGET_FILE:fuzz_${name}> -DCORPUS=${RL_CORPUS}/${name}
             -DWORK=${CMAKE_CURRENT_BINARY_DIR}/work/${name}
             -DARTIFACTS=${CMAKE_CURRENT_BINARY_DIR}/artifacts/${name}-
             -DMAX_LEN=${max_len} -DRSS_MB=${RINGLEADER_FUZZ_RSS_MB})
  add_test(NAME fuzz_${name}_seeds
           COMMAND ${CMAKE_COMMAND} ${common} -DMODE=seeds -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.cmake)
  add_test(NAME fuzz_${name}
           COMMAND ${CMAKE_COMMAND} ${common} -DMODE=fuzz -DSECONDS=${RINGLEADER_FUZZ_SECONDS}
                   -DSEED=${RINGLEADER_FUZZ_SEED} -P ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.cmake)
  math(EXPR limit "${RINGLEADER_FUZZ_SECONDS} + 120")
  set_tests_properties(fuzz_${name}_seeds PROPERTIES TIMEOUT 120)
  set_tests_properties(fuzz_${name} PROPERTIES TIMEOUT ${limit})
endfunction()

ringleader_fuzz_target(wire 4096)    # a message, a batch of up to 35 records
ringleader_fuzz_target(peers 4096)   # a script of up to a few hundred ops
ringleader_fuzz_target(node 4096)    # the same, with ticks
