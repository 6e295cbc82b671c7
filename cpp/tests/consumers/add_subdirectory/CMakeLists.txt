# Consumer 1: the core taken in with add_subdirectory(), the parent providing Eigen3::Eigen
# itself (ringleader must then not look for Eigen), and neither tests nor install rules of
# ringleader's in the parent's build.
cmake_minimum_required(VERSION 3.18)
project(consumer_add_subdirectory LANGUAGES C CXX)
set(RINGLEADER_SOURCE_DIR "" CACHE PATH "the ringleader checkout")

find_path(PARENT_EIGEN_DIR Eigen/Core PATH_SUFFIXES eigen3 REQUIRED)
add_library(Eigen3::Eigen INTERFACE IMPORTED)
set_target_properties(Eigen3::Eigen PROPERTIES INTERFACE_INCLUDE_DIRECTORIES ${PARENT_EIGEN_DIR})

add_subdirectory(${RINGLEADER_SOURCE_DIR} ringleader)

if(DEFINED Eigen3_DIR OR DEFINED CACHE{Eigen3_DIR})
  message(FATAL_ERROR "ringleader looked for Eigen although the parent provided Eigen3::Eigen")
endif()
if(TARGET test_controller OR RINGLEADER_BUILD_TESTS OR RINGLEADER_INSTALL)
  message(FATAL_ERROR "ringleader built tests or installs as a subproject")
endif()
if(NOT TARGET ringleader::core OR NOT TARGET ringleader::c)
  message(FATAL_ERROR "ringleader::core / ringleader::c missing")
endif()

add_executable(consumer_app ../app.cpp)
target_link_libraries(consumer_app PRIVATE ringleader::core)
add_executable(consumer_app_c ../app_c.c)
target_link_libraries(consumer_app_c PRIVATE ringleader::c)
add_custom_command(TARGET consumer_app POST_BUILD COMMAND consumer_app_c)
add_dependencies(consumer_app consumer_app_c)
