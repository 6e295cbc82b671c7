# Consumer 2: the installed package, find_package(ringleader CONFIG) with a version; the version
# file must also turn down an incompatible request.
cmake_minimum_required(VERSION 3.18)
project(consumer_find_package LANGUAGES C CXX)

find_package(ringleader 0.1 CONFIG REQUIRED COMPONENTS core c)
find_package(ringleader 1.0 CONFIG QUIET)  # SameMinorVersion: 0.1.x does not satisfy 1.0
if(ringleader_FOUND)
  message(FATAL_ERROR "ringleaderConfigVersion.cmake accepted 1.0 for ${ringleader_VERSION}")
endif()
find_package(ringleader 0.1 CONFIG REQUIRED)  # found again for what follows
message(STATUS "ringleader ${ringleader_VERSION} from ${ringleader_DIR}")
if(NOT ringleader_DIR MATCHES "stage")
  message(FATAL_ERROR "ringleader found outside the staging prefix: ${ringleader_DIR}")
endif()

add_executable(consumer_app ../app.cpp)
target_link_libraries(consumer_app PRIVATE ringleader::core)
add_executable(consumer_app_c ../app_c.c)
target_link_libraries(consumer_app_c PRIVATE ringleader::c)
add_custom_command(TARGET consumer_app POST_BUILD COMMAND consumer_app_c)
add_dependencies(consumer_app consumer_app_c)
