# ctest driver: run RUNNER (a command, '|'-separated) with its output into OUT, then CHECKER OUT.
#   cmake -DRUNNER=cmd|arg|... -DCHECKER=fw_check -DOUT=file -P run_check.cmake
string(REPLACE "|" ";" runner "${RUNNER}")
execute_process(COMMAND ${runner} OUTPUT_FILE ${OUT} ERROR_FILE ${OUT}.stderr
                RESULT_VARIABLE rc TIMEOUT 100)
file(READ ${OUT}.stderr err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "run failed (${rc}): ${runner}\n${err}")
endif()
execute_process(COMMAND ${CHECKER} ${OUT} RESULT_VARIABLE rc2)
if(NOT rc2 EQUAL 0)
  message(FATAL_ERROR "check failed (${rc2}): ${CHECKER} ${OUT}")
endif()
