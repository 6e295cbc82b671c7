# The firmware example: a Cortex-M4F image (QEMU's mps2-an386) running the fixed scenario of
# scenario.h through the C API, and its tests: the image run under qemu-system-arm and compared
# with the host's double build (fw_check, built for the host by ExternalProject), and the size
# check (scripts/firmware_size.py). Configured by the `firmware` preset (CMakePresets.json).
if(NOT CMAKE_CROSSCOMPILING)
  message(FATAL_ERROR "examples/firmware: configure with the firmware preset "
                      "(cmake/toolchains/arm-none-eabi-cortex-m4f.cmake)")
endif()
if(NOT TARGET ringleader_c)
  message(FATAL_ERROR "examples/firmware needs RINGLEADER_C_API=ON")
endif()

set(FW_LD ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an386.ld)
add_executable(ringleader_firmware main.c startup.c semihost.c run_scenario.c run_swarm.c)
set_target_properties(ringleader_firmware PROPERTIES SUFFIX .elf C_STANDARD 99
                      C_STANDARD_REQUIRED ON C_EXTENSIONS OFF LINK_DEPENDS ${FW_LD})
target_link_libraries(ringleader_firmware PRIVATE ringleader::c ringleader_strict_warnings)
target_compile_options(ringleader_firmware PRIVATE -fstack-usage)
target_link_options(ringleader_firmware PRIVATE -nostartfiles -T${FW_LD}
                    -Wl,-Map=$<TARGET_FILE_DIR:ringleader_firmware>/ringleader_firmware.map
                    -Wl,--print-memory-usage)
add_custom_command(TARGET ringleader_firmware POST_BUILD
                   COMMAND ${CMAKE_SIZE} $<TARGET_FILE:ringleader_firmware>)

# The host half: the double reference and comparer, built with the host's compiler.
include(ExternalProject)
set(FW_CHECK_DIR ${CMAKE_CURRENT_BINARY_DIR}/fw_check)
set(FW_CHECK_ARGS -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=${FW_CHECK_DIR}/install)
if(CMAKE_MAKE_PROGRAM)
  list(APPEND FW_CHECK_ARGS -DCMAKE_MAKE_PROGRAM=${CMAKE_MAKE_PROGRAM})
endif()
ExternalProject_Add(fw_check_host
  SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/check
  BINARY_DIR ${FW_CHECK_DIR}/build
  PREFIX ${FW_CHECK_DIR}
  CMAKE_ARGS ${FW_CHECK_ARGS}
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  BUILD_BYPRODUCTS ${FW_CHECK_DIR}/build/fw_check)
set(FW_CHECK ${FW_CHECK_DIR}/build/fw_check)

find_program(RINGLEADER_QEMU qemu-system-arm)
if(RINGLEADER_QEMU)
  set(FW_QEMU ${RINGLEADER_QEMU} -M mps2-an386 -cpu cortex-m4 -display none -monitor none
      -serial none -chardev stdio,id=semi
      -semihosting-config enable=on,target=native,chardev=semi
      -kernel $<TARGET_FILE:ringleader_firmware>)
  string(REPLACE ";" "|" FW_QEMU "${FW_QEMU}")
  add_test(NAME firmware_qemu_vs_host
           COMMAND ${CMAKE_COMMAND} "-DRUNNER=${FW_QEMU}" -DCHECKER=${FW_CHECK}
                   -DOUT=${CMAKE_CURRENT_BINARY_DIR}/qemu_output.txt
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/run_check.cmake)
  set_tests_properties(firmware_qemu_vs_host PROPERTIES TIMEOUT 120)
else()
  message(WARNING "qemu-system-arm not found: the emulated run is not tested")
endif()

find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME firmware_size
           COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/firmware_size.py
                   --elf $<TARGET_FILE:ringleader_firmware>
                   --lib $<TARGET_FILE:ringleader_c>
                   --su-dir ${PROJECT_BINARY_DIR}
                   --qemu-output ${CMAKE_CURRENT_BINARY_DIR}/qemu_output.txt
                   --nm ${CMAKE_NM} --size ${CMAKE_SIZE}
                   --check --markdown)
  if(RINGLEADER_QEMU)
    set_tests_properties(firmware_size PROPERTIES DEPENDS firmware_qemu_vs_host)
  endif()
else()
  message(WARNING "no Python 3: the firmware size check (scripts/firmware_size.py) is not a test")
endif()
