# Cross toolchain: GNU Arm Embedded (Debian: gcc-arm-none-eabi, libstdc++-arm-none-eabi-newlib)
# for a Cortex-M4F (ARMv7E-M, single-precision FPU, hard-float ABI), bare metal, newlib-nano.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(RINGLEADER_TOOLCHAIN_PREFIX arm-none-eabi- CACHE STRING "Cross tools' name prefix")
set(CMAKE_C_COMPILER ${RINGLEADER_TOOLCHAIN_PREFIX}gcc)
set(CMAKE_CXX_COMPILER ${RINGLEADER_TOOLCHAIN_PREFIX}g++)
set(CMAKE_ASM_COMPILER ${RINGLEADER_TOOLCHAIN_PREFIX}gcc)
set(CMAKE_OBJCOPY ${RINGLEADER_TOOLCHAIN_PREFIX}objcopy CACHE FILEPATH "")
set(CMAKE_SIZE ${RINGLEADER_TOOLCHAIN_PREFIX}size CACHE FILEPATH "")
set(CMAKE_NM ${RINGLEADER_TOOLCHAIN_PREFIX}nm CACHE FILEPATH "")
# No executable can be linked without a start-up and a linker script: test the compiler with a
# static library instead.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(RINGLEADER_MCU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(CMAKE_C_FLAGS_INIT "${RINGLEADER_MCU_FLAGS} -ffunction-sections -fdata-sections")
set(CMAKE_CXX_FLAGS_INIT "${RINGLEADER_MCU_FLAGS} -ffunction-sections -fdata-sections")
set(CMAKE_ASM_FLAGS_INIT "${RINGLEADER_MCU_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${RINGLEADER_MCU_FLAGS} --specs=nano.specs -Wl,--gc-sections")

# Programs run on the host; libraries and headers come from the toolchain. Eigen is header-only
# and lives with the host's packages, so packages are looked for on the host.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE NEVER)
