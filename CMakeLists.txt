# wavelight: top-level build. Layers: lib/ (the C library, kernels embedded from kernels/),
# cli/ (the relight driver), tests/ (ctest suite on PoCL), bench/ (benchmarks, never timed tests).
cmake_minimum_required(VERSION 3.20)

# The version lives in one place, the public header.
file(STRINGS include/wavelight.h _wl_ver REGEX "^#define WL_VERSION_(MAJOR|MINOR|PATCH) ")
foreach(_part MAJOR MINOR PATCH)
  string(REGEX REPLACE ".*WL_VERSION_${_part} ([0-9]+).*" "\\1" WL_${_part} "${_wl_ver}")
endforeach()
project(wavelight VERSION ${WL_MAJOR}.${WL_MINOR}.${WL_PATCH} LANGUAGES C CXX)
# The file formats (.wlt, .sh, journals) are little-endian and read through memcpy (lib/io/bytes.h).
if(CMAKE_C_BYTE_ORDER STREQUAL "BIG_ENDIAN")
  message(FATAL_ERROR "wavelight supports little-endian hosts only (its file formats are read in place)")
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(WL_WERROR "Treat warnings in wavelight's own code as errors" ON)
option(WL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(WL_BUILD_TESTS "Build the ctest suite" ON)
set(WL_PYTHON "" CACHE FILEPATH "Python with mitsuba, numpy and matplotlib (tools/setup.sh makes one)")
option(WL_CHECK_KERNELS "Compile every kernels/*.cl offline with clang at build time" ON)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

include(GNUInstallDirs)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(WavelightWarnings)

option(WL_FUZZ "Also build the libFuzzer binaries tests/fuzz (clang; tools/fuzz.sh sets this)" OFF)
if(WL_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "WL_FUZZ needs clang (CC=clang CXX=clang++); tools/fuzz.sh configures it")
  endif()
  # vptr checks would need the C++ UBSan runtime in the C harnesses; the C++ is one file of glue.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize=vptr
    -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(WL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(OpenCL REQUIRED)
# Debian's OpenImageIO CMake config names OpenCV's include folder, which is absent unless
# OpenCV's headers are installed; its pkg-config file has no such problem.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
# Scene loading: expat parses Mitsuba XML, Assimp reads OBJ/PLY meshes.
pkg_check_modules(EXPAT REQUIRED IMPORTED_TARGET expat)
pkg_check_modules(ASSIMP REQUIRED IMPORTED_TARGET assimp)
find_package(Threads REQUIRED)

add_subdirectory(kernels)
add_subdirectory(lib)
add_subdirectory(cli)
add_subdirectory(bench)

if(WL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

include(WavelightPackaging)
