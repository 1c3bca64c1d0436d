cmake_minimum_required(VERSION 3.25)
project(uwb_rtls VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(UWB_WERROR "Treat warnings as errors" OFF)
option(UWB_BUILD_TESTS "Build unit and integration tests" ON)
option(UWB_BUILD_BENCH "Build benchmarks" ON)
# libFuzzer targets of the untrusted-input decoders (fuzz/); clang only. The `fuzz` preset sets it
# together with the sanitizer flags (docs/fuzzing.md).
option(UWB_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (needs clang)" OFF)

# Every executable lands in <build dir>/bin.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
# Installed directories are 0755 whatever the umask (cmake --install and the Debian package alike).
set(CMAKE_INSTALL_DEFAULT_DIRECTORY_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ
    GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
include(UwbWarnings)
include(UwbTesting)
include(UwbWeb)

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
find_package(Protobuf REQUIRED)
find_package(nanopb CONFIG REQUIRED)
find_package(Threads REQUIRED)
if(UWB_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()

add_subdirectory(proto)
add_subdirectory(core)
add_subdirectory(firmware)
add_subdirectory(daemon)
add_subdirectory(sdk)
add_subdirectory(tests)
if(UWB_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
if(UWB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# Install rules and the Debian package (`--target package`): cmake/UwbPackage.cmake.
include(UwbPackage)
