# CMake toolchain file: Cortex-M4F bare metal with Debian's gcc-arm-none-eabi and picolibc
# (packages gcc-arm-none-eabi, picolibc-arm-none-eabi, libstdc++-arm-none-eabi-picolibc; installed by
# deploy/install-deps.sh). Used by firmware/mcu/image (deploy/build-mcu.sh).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

find_program(UWB_ARM_GCC arm-none-eabi-gcc)
find_program(UWB_ARM_GXX arm-none-eabi-g++)
if(NOT UWB_ARM_GCC OR NOT UWB_ARM_GXX)
  message(FATAL_ERROR "arm-none-eabi-gcc/g++ not found: run deploy/install-deps.sh (gcc-arm-none-eabi)")
endif()
set(CMAKE_C_COMPILER ${UWB_ARM_GCC})
set(CMAKE_CXX_COMPILER ${UWB_ARM_GXX})
set(CMAKE_ASM_COMPILER ${UWB_ARM_GCC})
# No host executables can run: compiler checks link a static library instead.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# Cortex-M4 with the single-precision FPU, hard-float ABI; picolibc (C) and its libstdc++ build (C++).
set(UWB_ARM_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16")
set(CMAKE_C_FLAGS_INIT "${UWB_ARM_CPU_FLAGS} --specs=picolibc.specs")
set(CMAKE_CXX_FLAGS_INIT "${UWB_ARM_CPU_FLAGS} --specs=picolibcpp.specs")
set(CMAKE_ASM_FLAGS_INIT "${UWB_ARM_CPU_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${UWB_ARM_CPU_FLAGS}")

find_program(CMAKE_OBJCOPY arm-none-eabi-objcopy)
find_program(CMAKE_SIZE arm-none-eabi-size)
find_program(CMAKE_NM arm-none-eabi-nm)

set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
