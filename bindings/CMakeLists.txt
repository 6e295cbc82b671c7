# ringleader._core: the pybind11 module (opt-in: -DRINGLEADER_PYTHON=ON; scikit-build-core sets it).
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(_core MODULE module.cpp peers.cpp node.cpp csv.cpp json.cpp mcap.cpp)
target_link_libraries(_core PRIVATE ringleader::core ringleader_fast)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(_core PRIVATE -O3 -Wall -Wextra)
endif()
install(TARGETS _core LIBRARY DESTINATION ringleader)
# The paper's scenarios ship inside the package, so `ringleader demo` works after `pip install`.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/scenarios/paper/ DESTINATION ringleader/scenarios
        FILES_MATCHING PATTERN "*.toml")
install(FILES ${PROJECT_SOURCE_DIR}/scenarios/demo.toml DESTINATION ringleader/scenarios)
