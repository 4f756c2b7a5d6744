# libwavelight: the C library. Host code is C11; image I/O is one C++ file because OpenImageIO
# is a C++ API. Kernels from kernels/ are compiled in as byte arrays.
add_library(wavelight SHARED
  context.c
  buffer.c
  diag.c
  cubemap.c
  envmap.c
  image_io.cpp
  haar.c
  select.c
  sky.c
  importance.c
  ${WL_KERNELS_EMBEDDED}
)
add_dependencies(wavelight wl_kernels_embedded)
add_library(wavelight::wavelight ALIAS wavelight)
target_include_directories(wavelight
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(wavelight PRIVATE OpenCL::OpenCL PkgConfig::OIIO Threads::Threads m)
target_compile_definitions(wavelight PRIVATE CL_TARGET_OPENCL_VERSION=120)
set_target_properties(wavelight PROPERTIES
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  PUBLIC_HEADER ${PROJECT_SOURCE_DIR}/include/wavelight.h)
wl_target_warnings(wavelight)
