cmake_minimum_required(VERSION 3.18)
project(ringleader VERSION 0.1.0 LANGUAGES CXX)

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(RINGLEADER_TOP_LEVEL ON)
else()
  set(RINGLEADER_TOP_LEVEL OFF)
endif()

option(RINGLEADER_BUILD_TESTS "Build the C++ tests (ctest)" ${RINGLEADER_TOP_LEVEL})
option(RINGLEADER_PYTHON "Build the Python module ringleader._core (needs pybind11)" OFF)
option(RINGLEADER_NATIVE "Compile the Python module for this machine's CPU (-march=native)" OFF)

# The core: header-only, depends on Eigen 3.4 and nothing else of ours.
if(NOT TARGET Eigen3::Eigen)
  find_package(Eigen3 3.4 REQUIRED NO_MODULE)
endif()
add_library(ringleader_core INTERFACE)
add_library(ringleader::core ALIAS ringleader_core)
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

if(RINGLEADER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(cpp/tests)
endif()

if(RINGLEADER_PYTHON)
  add_subdirectory(bindings)
endif()
