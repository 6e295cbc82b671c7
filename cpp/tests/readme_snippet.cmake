# ctest readme_snippet: run README.md's C++ snippet, then check its output line.
#   cmake -DSNIPPET=readme_snippet -DCHECKER=readme_snippet_check -P readme_snippet.cmake
execute_process(COMMAND ${SNIPPET} OUTPUT_VARIABLE out ERROR_VARIABLE err RESULT_VARIABLE rc
                TIMEOUT 60)
string(STRIP "${out}" out)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "README.md's C++ snippet exited with ${rc}:\n${out}\n${err}")
endif()
execute_process(COMMAND ${CHECKER} "${out}" RESULT_VARIABLE rc2 TIMEOUT 60)
if(NOT rc2 EQUAL 0)
  message(FATAL_ERROR "README.md's C++ snippet printed another force than the equations give")
endif()
