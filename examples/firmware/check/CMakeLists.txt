# Host half of the firmware example (built for the host by the firmware preset through
# ExternalProject, and by the host ctest directly): the double reference and comparer.
cmake_minimum_required(VERSION 3.18)
project(ringleader_fw_check LANGUAGES CXX)
set(RINGLEADER_C_API OFF CACHE BOOL "" FORCE)
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../../.. ringleader)
add_executable(fw_check check.cpp)
target_link_libraries(fw_check PRIVATE ringleader::core)
