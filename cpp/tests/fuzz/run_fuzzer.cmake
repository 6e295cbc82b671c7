# cmake -DMODE=seeds|fuzz -DFUZZER=<exe> -DCORPUS=<committed seed dir> -DWORK=<scratch dir>
#       -DARTIFACTS=<prefix> -DMAX_LEN=<bytes> -DRSS_MB=<MB> [-DSECONDS=<s> -DSEED=<n>]
#       -P run_fuzzer.cmake
# seeds: run the harness once on every committed seed (nothing is written anywhere);
# fuzz:  fuzz for SECONDS from the seeds with -seed=SEED, new inputs into WORK (emptied first).
# Fails on any crash, leak, timeout or sanitizer report (libFuzzer's exit status).
foreach(v MODE FUZZER CORPUS WORK ARTIFACTS MAX_LEN RSS_MB)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "run_fuzzer.cmake: -D${v}= missing")
  endif()
endforeach()
file(GLOB seeds LIST_DIRECTORIES false ${CORPUS}/*)
list(LENGTH seeds n_seeds)
if(n_seeds EQUAL 0)
  message(FATAL_ERROR "no seed inputs in ${CORPUS} (tests/fuzz/make_corpus.py writes them)")
endif()
get_filename_component(artifact_dir ${ARTIFACTS} DIRECTORY)
file(MAKE_DIRECTORY ${artifact_dir})
set(common -rss_limit_mb=${RSS_MB} -max_len=${MAX_LEN} -timeout=10
           -artifact_prefix=${ARTIFACTS})
if(MODE STREQUAL "seeds")
  execute_process(COMMAND ${FUZZER} ${common} ${seeds} RESULT_VARIABLE rc)
  set(what "${n_seeds} seed inputs of ${CORPUS}")
elseif(MODE STREQUAL "fuzz")
  foreach(v SECONDS SEED)
    if(NOT DEFINED ${v})
      message(FATAL_ERROR "run_fuzzer.cmake: -D${v}= missing")
    endif()
  endforeach()
  file(REMOVE_RECURSE ${WORK})
  file(MAKE_DIRECTORY ${WORK})
  # The first directory receives the new inputs; the committed corpus is only read.
  execute_process(COMMAND ${FUZZER} ${common} -seed=${SEED} -max_total_time=${SECONDS}
                          -print_final_stats=1 ${WORK} ${CORPUS}
                  RESULT_VARIABLE rc)
  set(what "fuzzing ${SECONDS} s from ${CORPUS}")
else()
  message(FATAL_ERROR "run_fuzzer.cmake: MODE must be seeds or fuzz, got '${MODE}'")
endif()
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${FUZZER}: ${what}: exit status ${rc} (the input is under ${artifact_dir})")
endif()
