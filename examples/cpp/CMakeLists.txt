# One robot's loop on the C++ core (README.md here). Takes the installed core,
# find_package(ringleader CONFIG); without one, the source tree this folder sits in.
cmake_minimum_required(VERSION 3.18)
project(ringleader_example_cpp LANGUAGES CXX)

set(RINGLEADER_SOURCE_DIR "${CMAKE_CURRENT_LIST_DIR}/../.." CACHE PATH
    "ringleader's source tree, used when no installed package is found (empty: never)")

find_package(ringleader 0.1 CONFIG QUIET)
if(ringleader_FOUND)
  message(STATUS "ringleader ${ringleader_VERSION}: the installed package in ${ringleader_DIR}")
elseif(RINGLEADER_SOURCE_DIR AND EXISTS "${RINGLEADER_SOURCE_DIR}/cpp/include/ringleader/controller.hpp")
  message(STATUS "ringleader: the source tree ${RINGLEADER_SOURCE_DIR}")
  set(RINGLEADER_C_API OFF)  # the header-only core is all this example needs
  add_subdirectory(${RINGLEADER_SOURCE_DIR} ringleader EXCLUDE_FROM_ALL)
else()
  message(FATAL_ERROR "ringleader not found: install it (cmake --install, docs/firmware.md) and "
                      "pass -DCMAKE_PREFIX_PATH=<prefix>, or pass -DRINGLEADER_SOURCE_DIR=<checkout>")
endif()

add_executable(one_robot one_robot.cpp)
target_link_libraries(one_robot PRIVATE ringleader::core)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(one_robot PRIVATE -Wall -Wextra -Wpedantic)
endif()
