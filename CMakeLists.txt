cmake_minimum_required(VERSION 3.18)
project(ringleader VERSION 0.1.0 LANGUAGES CXX)

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(RINGLEADER_TOP_LEVEL ON)
else()
  set(RINGLEADER_TOP_LEVEL OFF)
endif()
# A wheel build (scikit-build-core) gets the module only: no C library, no CMake package.
if(DEFINED SKBUILD)
  set(RINGLEADER_EXTRAS_DEFAULT OFF)
else()
  set(RINGLEADER_EXTRAS_DEFAULT ${RINGLEADER_TOP_LEVEL})
endif()

if(RINGLEADER_TOP_LEVEL AND NOT CMAKE_CROSSCOMPILING)
  set(RINGLEADER_TESTS_DEFAULT ON)
else()
  set(RINGLEADER_TESTS_DEFAULT OFF)
endif()
option(RINGLEADER_BUILD_TESTS "Build the C++ tests (ctest)" ${RINGLEADER_TESTS_DEFAULT})
option(RINGLEADER_PYTHON "Build the Python module ringleader._core (needs pybind11)" OFF)
option(RINGLEADER_NATIVE "Compile the Python module for this machine's CPU (-march=native)" OFF)
option(RINGLEADER_INSTALL "Install the headers, the C library and the CMake package"
       ${RINGLEADER_EXTRAS_DEFAULT})
if(DEFINED SKBUILD)
  option(RINGLEADER_C_API "Build the C API library ringleader::c" OFF)
else()
  option(RINGLEADER_C_API "Build the C API library ringleader::c" ON)
endif()
option(RINGLEADER_EMBEDDED
       "Embedded profile: build the C library with the profile (no exceptions, no RTTI) and test it"
       OFF)
option(RINGLEADER_FIRMWARE "Build the Cortex-M4F example (examples/firmware; cross toolchain)" OFF)
option(RINGLEADER_FUZZ
       "Build the libFuzzer harnesses of the receive path and their ctest (clang; docs/fuzzing.md)"
       OFF)
set(RINGLEADER_MAX_NEIGHBOURS 16 CACHE STRING "Embedded profile / C API: neighbours one robot holds")
set(RINGLEADER_MAX_OBSTACLES 4 CACHE STRING "Embedded profile / C API: obstacles one robot handles")
set(RINGLEADER_NODE_HISTORY 64 CACHE STRING "C API: ticks of leader history one rl_node keeps")
set(RINGLEADER_SANITIZE "" CACHE STRING "Sanitizers for the host tests, e.g. address,undefined")

# The core: header-only, depends on Eigen 3.4 and nothing else of ours.
# Which Eigen (docs/install.md): a parent project's Eigen3::Eigen target; else one the user names
# (-DEigen3_DIR=..., Eigen3_ROOT, CMAKE_PREFIX_PATH); else the one pip installs from PyPI
# (cmeel-eigen, in pyproject's build-system.requires: <site-packages>/cmeel.prefix, found through
# scikit-build-core's CMAKE_PREFIX_PATH or by asking the Python that runs the build); else the
# system's (/usr, e.g. Debian's libeigen3-dev). The cmeel prefix is a HINT, so it comes after the
# user's paths and before the system's.
if(NOT TARGET Eigen3::Eigen)
  set(RINGLEADER_EIGEN_HINTS "")
  foreach(dir IN LISTS CMAKE_PREFIX_PATH)  # scikit-build-core lists the build env's site-packages
    if(IS_DIRECTORY "${dir}/cmeel.prefix")
      list(APPEND RINGLEADER_EIGEN_HINTS "${dir}/cmeel.prefix")
    endif()
  endforeach()
  if(NOT Eigen3_DIR AND NOT RINGLEADER_EIGEN_HINTS)
    # A plain `cmake` in a venv: ask its Python (skbuild's, or python3 on PATH) where cmeel is.
    if(Python_EXECUTABLE)
      set(RINGLEADER_EIGEN_PYTHON "${Python_EXECUTABLE}")
    else()
      find_program(RINGLEADER_EIGEN_PYTHON NAMES python3 python)
    endif()
    if(RINGLEADER_EIGEN_PYTHON)
      execute_process(COMMAND "${RINGLEADER_EIGEN_PYTHON}" -m cmeel cmake  # cmeel's own CLI
                      OUTPUT_VARIABLE RINGLEADER_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE
                      ERROR_QUIET RESULT_VARIABLE RINGLEADER_CMEEL_RC)
      if(RINGLEADER_CMEEL_RC EQUAL 0 AND RINGLEADER_CMEEL_PREFIX)
        string(REPLACE ":" ";" RINGLEADER_CMEEL_PREFIX "${RINGLEADER_CMEEL_PREFIX}")
        list(APPEND RINGLEADER_EIGEN_HINTS ${RINGLEADER_CMEEL_PREFIX})
      endif()
    endif()
  endif()
  find_package(Eigen3 3.4 NO_MODULE HINTS ${RINGLEADER_EIGEN_HINTS})
  if(NOT Eigen3_FOUND)
    message(FATAL_ERROR "ringleader needs Eigen 3.4 (header-only). Either "
                        "`pip install cmeel-eigen` into the Python that runs CMake (pip install . "
                        "does it for you), or pass -DEigen3_DIR=<dir with Eigen3Config.cmake>, or "
                        "install your system's (Debian: apt-get install libeigen3-dev).")
  endif()
  message(STATUS "ringleader: Eigen ${Eigen3_VERSION} from ${Eigen3_DIR}")
endif()
add_library(ringleader_core INTERFACE)
add_library(ringleader::core ALIAS ringleader_core)
set_target_properties(ringleader_core PROPERTIES EXPORT_NAME core)
target_include_directories(ringleader_core INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(ringleader_core INTERFACE Eigen3::Eigen)
target_compile_features(ringleader_core INTERFACE cxx_std_17)

# Flags that let the stepper's all-pairs loop vectorize (used by the module, tests, benchmarks).
add_library(ringleader_fast INTERFACE)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(ringleader_fast INTERFACE -fopenmp-simd -fno-math-errno)
  target_compile_definitions(ringleader_fast INTERFACE RINGLEADER_OMP_SIMD=1)
  if(RINGLEADER_NATIVE)
    target_compile_options(ringleader_fast INTERFACE -march=native)
  endif()
endif()

# The embedded profile, for any target that links it (the C library under RINGLEADER_EMBEDDED,
# the firmware, the embedded tests, and a firmware project's own code): the capacities as the
# templates' defaults, no exceptions, no RTTI, no Eigen I/O. Scalar: the C API is float.
add_library(ringleader_embedded INTERFACE)
add_library(ringleader::embedded ALIAS ringleader_embedded)
set_target_properties(ringleader_embedded PROPERTIES EXPORT_NAME embedded)
target_link_libraries(ringleader_embedded INTERFACE ringleader_core)
target_compile_definitions(ringleader_embedded INTERFACE
  RINGLEADER_EMBEDDED=1
  RINGLEADER_DEFAULT_MAX_NEIGHBOURS=${RINGLEADER_MAX_NEIGHBOURS}
  RINGLEADER_DEFAULT_MAX_OBSTACLES=${RINGLEADER_MAX_OBSTACLES}
  EIGEN_NO_IO)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(ringleader_embedded INTERFACE
    $<$<COMPILE_LANGUAGE:CXX>:-fno-exceptions -fno-rtti>)
endif()

# Strict warnings for our own compiled code (C library, embedded tests, firmware); build only.
add_library(ringleader_strict_warnings INTERFACE)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(ringleader_strict_warnings INTERFACE
    -Wall -Wextra -Wpedantic -Werror
    -Wconversion -Wsign-conversion -Wdouble-promotion -Wshadow -Wcast-align -Wcast-qual
    -Wnull-dereference -Wundef -Wformat=2 -Wmissing-declarations -Wredundant-decls
    -Wimplicit-fallthrough
    $<$<COMPILE_LANGUAGE:CXX>:-Wold-style-cast -Wnon-virtual-dtor -Woverloaded-virtual>
    $<$<COMPILE_LANGUAGE:C>:-Wstrict-prototypes -Wmissing-prototypes>)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(ringleader_strict_warnings INTERFACE
      -Wduplicated-cond -Wduplicated-branches -Wlogical-op -Wno-psabi
      $<$<COMPILE_LANGUAGE:CXX>:-Wuseless-cast>)
  endif()
endif()

# The C API over one robot's onboard controller (cpp/include/ringleader/c/ringleader.h).
if(RINGLEADER_C_API)
  add_library(ringleader_c STATIC cpp/src/ringleader_c.cpp)
  add_library(ringleader::c ALIAS ringleader_c)
  set_target_properties(ringleader_c PROPERTIES EXPORT_NAME c OUTPUT_NAME ringleader_c)
  target_link_libraries(ringleader_c PUBLIC ringleader_core
                        PRIVATE $<BUILD_INTERFACE:ringleader_strict_warnings>)
  target_compile_definitions(ringleader_c PUBLIC
    RL_MAX_NEIGHBOURS=${RINGLEADER_MAX_NEIGHBOURS} RL_MAX_OBSTACLES=${RINGLEADER_MAX_OBSTACLES}
    RL_NODE_HISTORY=${RINGLEADER_NODE_HISTORY})
  if(RINGLEADER_EMBEDDED)
    target_link_libraries(ringleader_c PRIVATE ringleader_embedded)
  endif()
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(ringleader_c PRIVATE -fno-math-errno)
    if(CMAKE_CROSSCOMPILING AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
      # <obj>.su and <obj>.ci (frames, call graph): scripts/firmware_size.py, docs/firmware.md
      target_compile_options(ringleader_c PRIVATE -fstack-usage -fcallgraph-info=su)
    endif()
  endif()
endif()

if(RINGLEADER_BUILD_TESTS OR RINGLEADER_FIRMWARE)
  enable_language(C)  # the C API's test and the firmware are C
  enable_testing()
endif()
if(RINGLEADER_BUILD_TESTS)
  add_subdirectory(cpp/tests)
endif()

if(RINGLEADER_FIRMWARE)
  add_subdirectory(examples/firmware)
endif()

# libFuzzer + ASan + UBSan on the receive path (cpp/tests/fuzz/, the `fuzz` preset).
if(RINGLEADER_FUZZ)
  enable_testing()
  add_subdirectory(cpp/tests/fuzz)
endif()

if(RINGLEADER_PYTHON)
  add_subdirectory(bindings)
endif()

# `cmake --install`: headers, the C library, and a relocatable CMake package
# (find_package(ringleader 0.1 CONFIG) -> ringleader::core, ringleader::embedded, ringleader::c).
if(RINGLEADER_INSTALL)
  include(GNUInstallDirs)
  include(CMakePackageConfigHelpers)
  set(RINGLEADER_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/ringleader)
  install(DIRECTORY cpp/include/ringleader DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  set(RINGLEADER_EXPORTED ringleader_core ringleader_embedded)
  if(RINGLEADER_C_API)
    list(APPEND RINGLEADER_EXPORTED ringleader_c)
  endif()
  install(TARGETS ${RINGLEADER_EXPORTED} EXPORT ringleaderTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT ringleaderTargets NAMESPACE ringleader:: DESTINATION ${RINGLEADER_CMAKE_DIR})
  configure_package_config_file(cmake/ringleaderConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/ringleaderConfig.cmake INSTALL_DESTINATION ${RINGLEADER_CMAKE_DIR})
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ringleaderConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ringleaderConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/ringleaderConfigVersion.cmake
          DESTINATION ${RINGLEADER_CMAKE_DIR})
endif()
