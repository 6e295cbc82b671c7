# One behaviour-named test program per header; each runs its checks for float and double.
# (test_embedded_*.cpp are the embedded profile's, below.)
file(GLOB RINGLEADER_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
list(FILTER RINGLEADER_TEST_SOURCES EXCLUDE REGEX "test_embedded_[^/]*$")

# Sanitizers (the embedded preset sets RINGLEADER_SANITIZE), except for the programs that
# replace malloc themselves (the allocation guards).
function(ringleader_sanitize target)
  if(RINGLEADER_SANITIZE AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -fsanitize=${RINGLEADER_SANITIZE}
                           -fno-sanitize-recover=all -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=${RINGLEADER_SANITIZE})
  endif()
endfunction()

foreach(src ${RINGLEADER_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ringleader::core ringleader_fast)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${name} PRIVATE -Wall -Wextra -Wpedantic -Werror)
  endif()
  if(NOT name STREQUAL "test_no_alloc")
    ringleader_sanitize(${name})
  endif()
  add_test(NAME ${name} COMMAND ${name})
endforeach()

# The same kernel test compiled for this machine's CPU (-march=native), so that a native build
# (RINGLEADER_NATIVE=ON) is checked too: when -march=native targets AVX-512F, it must run the
# AVX-512 kernel (--expect avx512).
include(CheckCXXCompilerFlag)
include(CheckCXXSourceCompiles)
check_cxx_compiler_flag(-march=native RINGLEADER_HAS_MARCH_NATIVE)
if(RINGLEADER_HAS_MARCH_NATIVE)
  set(CMAKE_REQUIRED_FLAGS -march=native)
  check_cxx_source_compiles("#ifndef __AVX512F__\n#error no AVX-512F\n#endif\nint main() { return 0; }"
                            RINGLEADER_MARCH_NATIVE_AVX512F)
  unset(CMAKE_REQUIRED_FLAGS)
  add_executable(test_pairs_native_cpu test_pairs_native.cpp)
  target_link_libraries(test_pairs_native_cpu PRIVATE ringleader::core ringleader_fast)
  target_compile_options(test_pairs_native_cpu PRIVATE -march=native -Wall -Wextra -Wpedantic -Werror)
  if(RINGLEADER_MARCH_NATIVE_AVX512F)
    add_test(NAME test_pairs_native_cpu COMMAND test_pairs_native_cpu --expect avx512)
  else()
    add_test(NAME test_pairs_native_cpu COMMAND test_pairs_native_cpu)
  endif()
endif()

# --- The portable build's run-time dispatch (charges.hpp, docs/install.md) ------------------
# test_pairs_native above is built for the compiler's default target (baseline x86-64 here) and
# chooses the kernel at run time. Here it is told which kernel it must have picked: on this CPU
# (AVX-512F or not, from /proc/cpuinfo, not from the code under test), and under Debian's
# qemu-user emulating a CPU without AVX-512 (Haswell-v4: AVX2 + FMA; Nehalem-v2: SSE4.2), where
# an AVX-512 instruction outside the dispatch would die with SIGILL.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND NOT CMAKE_CROSSCOMPILING
   AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  if(EXISTS /proc/cpuinfo)
    file(STRINGS /proc/cpuinfo RL_CPU_FLAGS REGEX "^flags" LIMIT_COUNT 1)
    if(RL_CPU_FLAGS MATCHES " avx512f( |$)")
      set(RL_CPU_KERNEL avx512)
    else()
      set(RL_CPU_KERNEL portable)
    endif()
    add_test(NAME test_pairs_dispatch_cpu COMMAND test_pairs_native --expect ${RL_CPU_KERNEL})
  endif()
  find_program(RL_QEMU_X86_64 qemu-x86_64)
  if(RL_QEMU_X86_64 AND NOT RINGLEADER_SANITIZE)  # (the sanitizers' runtimes and qemu-user: no)
    foreach(cpu Haswell-v4 Nehalem-v2)
      string(TOLOWER "${cpu}" cpu_name)
      string(REGEX REPLACE "-v[0-9]+$" "" cpu_name "${cpu_name}")
      add_test(NAME test_pairs_dispatch_qemu_${cpu_name}
               COMMAND ${RL_QEMU_X86_64} -cpu ${cpu} $<TARGET_FILE:test_pairs_native>
                       --expect portable)
    endforeach()
  else()
    message(STATUS "ringleader: no qemu-x86_64 (Debian: qemu-user): the dispatch is not tested on "
                   "a CPU without AVX-512")
  endif()
endif()

# The portable path on aarch64: the kernel test cross-compiled with Debian's g++-aarch64-linux-gnu
# (no x86 header may be included there) and run under qemu-aarch64 (qemu-user), where it must
# pick the portable loop and agree with the reference (cpp/tests/aarch64/).
if(NOT CMAKE_CROSSCOMPILING)
  find_program(RL_AARCH64_CXX aarch64-linux-gnu-g++)
  find_program(RL_QEMU_AARCH64 qemu-aarch64)
  if(RL_AARCH64_CXX AND RL_QEMU_AARCH64)
    get_target_property(RL_EIGEN_INCLUDE Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
    set(RL_AARCH64_ARGS --build-generator ${CMAKE_GENERATOR})
    if(CMAKE_MAKE_PROGRAM)
      list(APPEND RL_AARCH64_ARGS --build-makeprogram ${CMAKE_MAKE_PROGRAM})
    endif()
    add_test(NAME test_pairs_aarch64
             COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${CMAKE_CURRENT_SOURCE_DIR}/aarch64
                     ${CMAKE_CURRENT_BINARY_DIR}/aarch64 ${RL_AARCH64_ARGS}
                     --build-project ringleader_aarch64
                     --build-options -DCMAKE_BUILD_TYPE=Release
                                     -DCMAKE_CXX_COMPILER=${RL_AARCH64_CXX}
                                     -DRL_QEMU=${RL_QEMU_AARCH64}
                                     -DRL_INCLUDE=${PROJECT_SOURCE_DIR}/cpp/include
                                     -DRL_EIGEN_INCLUDE=${RL_EIGEN_INCLUDE})
  else()
    message(STATUS "ringleader: no aarch64-linux-gnu-g++ or qemu-aarch64 (Debian: "
                   "g++-aarch64-linux-gnu, qemu-user): the aarch64 build is not tested")
  endif()
endif()

# --- README.md's C++ snippet: its first ```cpp block, compiled and run -----------------------
# Extracted at configure time (a README edit re-runs the configure); readme_snippet_check
# computes the same force from the paper's equations and compares it with what the snippet prints.
set(RL_README ${PROJECT_SOURCE_DIR}/README.md)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${RL_README})
file(READ ${RL_README} RL_README_TEXT)
string(FIND "${RL_README_TEXT}" "```cpp\n" RL_SNIPPET_BEGIN)
if(RL_SNIPPET_BEGIN EQUAL -1)
  message(FATAL_ERROR "${RL_README}: no ```cpp block found (ctest readme_snippet compiles the "
                      "first one, the program of the section \"From C++\")")
endif()
math(EXPR RL_SNIPPET_BEGIN "${RL_SNIPPET_BEGIN} + 7")
string(SUBSTRING "${RL_README_TEXT}" ${RL_SNIPPET_BEGIN} -1 RL_SNIPPET)
string(FIND "${RL_SNIPPET}" "\n```" RL_SNIPPET_END)
if(RL_SNIPPET_END EQUAL -1)
  message(FATAL_ERROR "${RL_README}: the first ```cpp block has no closing ```")
endif()
string(SUBSTRING "${RL_SNIPPET}" 0 ${RL_SNIPPET_END} RL_SNIPPET)
if(NOT RL_SNIPPET MATCHES "int main\\(")
  message(FATAL_ERROR "${RL_README}: the first ```cpp block is not a whole program (no main)")
endif()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/readme_snippet.cpp.new
     "// Extracted from ${RL_README} at configure time; do not edit.\n${RL_SNIPPET}\n")
configure_file(${CMAKE_CURRENT_BINARY_DIR}/readme_snippet.cpp.new
               ${CMAKE_CURRENT_BINARY_DIR}/readme_snippet.cpp COPYONLY)  # rebuilt only if changed
add_executable(readme_snippet ${CMAKE_CURRENT_BINARY_DIR}/readme_snippet.cpp)
target_link_libraries(readme_snippet PRIVATE ringleader::core)
add_executable(readme_snippet_check readme_snippet_check.cpp)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(readme_snippet PRIVATE -Wall -Wextra -Wpedantic -Werror)
  target_compile_options(readme_snippet_check PRIVATE -Wall -Wextra -Wpedantic -Werror)
endif()
ringleader_sanitize(readme_snippet)
add_test(NAME readme_snippet
         COMMAND ${CMAKE_COMMAND} -DSNIPPET=$<TARGET_FILE:readme_snippet>
                 -DCHECKER=$<TARGET_FILE:readme_snippet_check>
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/readme_snippet.cmake)

# --- The embedded profile, checked on the host ----------------------------------------------
# Every header under the strict warnings (-Wconversion -Wdouble-promotion -Wshadow ... -Werror),
# no exceptions, no RTTI, no iostream, the profile's capacities: compiled in every configuration.
add_executable(test_embedded_profile test_embedded_profile.cpp)
target_link_libraries(test_embedded_profile PRIVATE ringleader_embedded ringleader_strict_warnings)
ringleader_sanitize(test_embedded_profile)
add_test(NAME test_embedded_profile COMMAND test_embedded_profile)

if(RINGLEADER_C_API)
  # No heap in the control step: Eigen's runtime no-malloc check and a malloc/new counting guard
  # around Onboard<float>, Controller<float> and the C API's step.
  add_executable(test_embedded_no_alloc test_embedded_no_alloc.cpp)
  target_link_libraries(test_embedded_no_alloc PRIVATE ringleader::c ringleader_embedded
                        ringleader_strict_warnings)
  add_test(NAME test_embedded_no_alloc COMMAND test_embedded_no_alloc)

  # The C API from C.
  add_executable(test_c_api test_c_api.c)
  set_target_properties(test_c_api PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_link_libraries(test_c_api PRIVATE ringleader::c ringleader_strict_warnings)
  if(NOT MSVC)
    target_link_libraries(test_c_api PRIVATE m)
  endif()
  ringleader_sanitize(test_c_api)
  add_test(NAME test_c_api COMMAND test_c_api)

  # The firmware example's C program built for the host, compared with the double reference
  # (the firmware preset runs the same comparison on the Cortex-M4F image under QEMU).
  set(FW ${PROJECT_SOURCE_DIR}/examples/firmware)
  add_executable(fw_scenario_host ${FW}/host_main.c ${FW}/run_scenario.c ${FW}/run_swarm.c)
  set_target_properties(fw_scenario_host PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
  target_link_libraries(fw_scenario_host PRIVATE ringleader::c ringleader_strict_warnings)
  ringleader_sanitize(fw_scenario_host)
  add_executable(fw_check ${FW}/check/check.cpp)
  target_link_libraries(fw_check PRIVATE ringleader::core)
  add_test(NAME firmware_scenario_host_vs_double
           COMMAND ${CMAKE_COMMAND} -DRUNNER=$<TARGET_FILE:fw_scenario_host>
                   -DCHECKER=$<TARGET_FILE:fw_check>
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/fw_scenario_host.txt
                   -P ${FW}/run_check.cmake)
endif()

# --- The ways in: consumer projects (cpp/tests/consumers/) ----------------------------------
if(RINGLEADER_TOP_LEVEL AND NOT CMAKE_CROSSCOMPILING)
  set(RL_CONSUMER_ARGS --build-generator ${CMAKE_GENERATOR})
  if(CMAKE_MAKE_PROGRAM)
    list(APPEND RL_CONSUMER_ARGS --build-makeprogram ${CMAKE_MAKE_PROGRAM})
  endif()
  # The consumers take the Eigen this build found (the venv's cmeel-eigen, or a given one), so
  # that no system Eigen is needed: its CMake package dir, and for the parent that provides
  # Eigen3::Eigen itself, its include directory.
  get_target_property(RL_CONSUMER_EIGEN_INCLUDE Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
  set(RL_CONSUMER_EIGEN -DEigen3_DIR=${Eigen3_DIR})
  set(RL_CONSUMERS ${CMAKE_CURRENT_SOURCE_DIR}/consumers)
  set(RL_CONSUMERS_BIN ${CMAKE_CURRENT_BINARY_DIR}/consumers)
  # add_subdirectory(), with the parent providing Eigen3::Eigen itself.
  add_test(NAME consumer_add_subdirectory
           COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${RL_CONSUMERS}/add_subdirectory
                   ${RL_CONSUMERS_BIN}/add_subdirectory ${RL_CONSUMER_ARGS}
                   --build-project consumer_add_subdirectory
                   --build-options -DCMAKE_BUILD_TYPE=Release
                                   -DRINGLEADER_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                                   -DPARENT_EIGEN_DIR=${RL_CONSUMER_EIGEN_INCLUDE}
                   --test-command consumer_app)
  # examples/cpp (one robot's loop) from the source tree: its add_subdirectory fallback.
  set(RL_EXAMPLE_CPP ${PROJECT_SOURCE_DIR}/examples/cpp)
  add_test(NAME example_cpp_source_tree
           COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${RL_EXAMPLE_CPP}
                   ${RL_CONSUMERS_BIN}/example_cpp_source_tree ${RL_CONSUMER_ARGS}
                   --build-project ringleader_example_cpp
                   --build-options -DCMAKE_BUILD_TYPE=Release ${RL_CONSUMER_EIGEN}
                                   -DCMAKE_DISABLE_FIND_PACKAGE_ringleader=ON
                                   -DRINGLEADER_SOURCE_DIR=${PROJECT_SOURCE_DIR}
                   --test-command one_robot)
  if(RINGLEADER_INSTALL)
    # find_package(ringleader CONFIG) after `cmake --install` of this build into a staging prefix.
    add_test(NAME consumer_install
             COMMAND ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR}
                     --prefix ${RL_CONSUMERS_BIN}/stage --config $<CONFIG>)
    set_tests_properties(consumer_install PROPERTIES FIXTURES_SETUP ringleader_staged)
    add_test(NAME consumer_find_package
             COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${RL_CONSUMERS}/find_package
                     ${RL_CONSUMERS_BIN}/find_package ${RL_CONSUMER_ARGS}
                     --build-project consumer_find_package
                     --build-options -DCMAKE_BUILD_TYPE=Release ${RL_CONSUMER_EIGEN}
                                     -DCMAKE_PREFIX_PATH=${RL_CONSUMERS_BIN}/stage
                     --test-command consumer_app)
    set_tests_properties(consumer_find_package PROPERTIES FIXTURES_REQUIRED ringleader_staged)
    # examples/cpp against the installed package (its fallback to the source tree turned off).
    add_test(NAME example_cpp_installed
             COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${RL_EXAMPLE_CPP}
                     ${RL_CONSUMERS_BIN}/example_cpp_installed ${RL_CONSUMER_ARGS}
                     --build-project ringleader_example_cpp
                     --build-options -DCMAKE_BUILD_TYPE=Release ${RL_CONSUMER_EIGEN}
                                     -DCMAKE_PREFIX_PATH=${RL_CONSUMERS_BIN}/stage
                                     -DRINGLEADER_SOURCE_DIR=
                     --test-command one_robot)
    set_tests_properties(example_cpp_installed PROPERTIES FIXTURES_REQUIRED ringleader_staged)
  endif()
endif()

# --- benchmarks/bench_safety.cpp: the safety filter's cost (a speed script, not a test) -------
add_executable(bench_safety ${PROJECT_SOURCE_DIR}/benchmarks/bench_safety.cpp)
target_link_libraries(bench_safety PRIVATE ringleader::core)
