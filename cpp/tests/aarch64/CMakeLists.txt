# The portable path on aarch64 (ctest test_pairs_aarch64 of cpp/tests/CMakeLists.txt): the kernel
# test test_pairs_native.cpp (the stepper, charges.hpp, the reference) cross-compiled with
# Debian's aarch64-linux-gnu-g++, linked statically, and run under qemu-aarch64 after the build:
# it must pick the portable loop (no x86 code on aarch64) and agree with the reference.
cmake_minimum_required(VERSION 3.18)
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
project(ringleader_aarch64 LANGUAGES CXX)
set(RL_INCLUDE "" CACHE PATH "ringleader's cpp/include")
set(RL_EIGEN_INCLUDE "" CACHE PATH "Eigen 3.4's include directory (header-only)")
set(RL_QEMU "" CACHE FILEPATH "qemu-aarch64")

add_executable(test_pairs_aarch64 ${CMAKE_CURRENT_LIST_DIR}/../test_pairs_native.cpp)
target_include_directories(test_pairs_aarch64 PRIVATE ${RL_INCLUDE} ${CMAKE_CURRENT_LIST_DIR}/..)
target_include_directories(test_pairs_aarch64 SYSTEM PRIVATE ${RL_EIGEN_INCLUDE})
target_compile_features(test_pairs_aarch64 PRIVATE cxx_std_17)
# As ringleader_fast compiles the module (the vectorizable loop), with the tests' warnings.
target_compile_options(test_pairs_aarch64 PRIVATE -fopenmp-simd -fno-math-errno
                       -Wall -Wextra -Wpedantic -Werror)
target_compile_definitions(test_pairs_aarch64 PRIVATE RINGLEADER_OMP_SIMD=1)
target_link_options(test_pairs_aarch64 PRIVATE -static)
add_custom_command(TARGET test_pairs_aarch64 POST_BUILD
                   COMMAND ${RL_QEMU} $<TARGET_FILE:test_pairs_aarch64> --expect portable
                   COMMENT "test_pairs_aarch64 under qemu-aarch64")
