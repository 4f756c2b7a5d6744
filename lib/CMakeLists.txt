# libwavelight: the C library. Host code is C11; image I/O is one C++ file because OpenImageIO
# is a C++ API. Kernels from kernels/ are compiled in as byte arrays.
# Folders are subsystems (docs/ARCHITECTURE.md); includes are relative to lib/ ("io/io.h"), and
# kernels/ is on the path for the one header the host shares with the kernels (wl_contract.h).
add_library(wavelight SHARED
  core/context.c
  core/buffer.c
  core/diag.c
  core/parallel.c
  core/options.c
  io/mapped_file.c
  formats/image_io.cpp
  formats/miss_info.c
  wavelet/haar.c
  wavelet/select.c
  wavelet/linear.c
  wavelet/encode.c
  sphere/cubemap.c
  sphere/envmap.c
  sphere/sh.c
  sphere/sky.c
  sphere/environment.c
  scene/xform.c
  trace/sampling.c
  double_product/transport.c
  double_product/product.c
  double_product/sh_transport.c
  double_product/importance.c
  triple_product/tripling.c
  triple_product/product.c
  ${WL_KERNELS_EMBEDDED}
)
add_dependencies(wavelight wl_kernels_embedded)
add_library(wavelight::wavelight ALIAS wavelight)
target_include_directories(wavelight
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/kernels)
target_link_libraries(wavelight PRIVATE OpenCL::OpenCL PkgConfig::OIIO Threads::Threads m)
target_compile_definitions(wavelight PRIVATE CL_TARGET_OPENCL_VERSION=120)
set_target_properties(wavelight PROPERTIES
  C_VISIBILITY_PRESET hidden CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  PUBLIC_HEADER ${PROJECT_SOURCE_DIR}/include/wavelight.h)
wl_target_warnings(wavelight)

# The I/O layer and the file formats' parsers and writers need no OpenCL, no device and no other
# dependency: in their own object library, so the fuzz harnesses and tests that read files link
# them alone (tests/fuzz/fuzz.cmake), which proves it.
add_library(wavelight_formats OBJECT io/codec.c io/atomic_file.c io/journal.c io/container.c
  formats/wlt.c formats/sht.c formats/miss.c scene/camera.c)
target_include_directories(wavelight_formats PRIVATE ${PROJECT_SOURCE_DIR}/include
  ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/kernels)
target_compile_definitions(wavelight_formats PRIVATE CL_TARGET_OPENCL_VERSION=120)
target_link_libraries(wavelight_formats PRIVATE OpenCL::OpenCL) # headers only: nothing is called
set_target_properties(wavelight_formats PROPERTIES C_VISIBILITY_PRESET hidden)
wl_target_warnings(wavelight_formats)
target_link_libraries(wavelight PRIVATE wavelight_formats)

# Scenes (Mitsuba XML through expat, meshes through Assimp, BSDFs) in their own object library, so
# that tests linking $<TARGET_OBJECTS:wavelight> do not inherit the expat and Assimp dependencies.
# (scene/camera.c and scene/xform.c need neither and are in the library itself.)
add_library(wavelight_scene OBJECT scene/scene.c scene/xml.c scene/properties.c scene/plugins.c
  scene/mesh.c scene/bsdf.c)
target_include_directories(wavelight_scene PRIVATE ${PROJECT_SOURCE_DIR}/include
  ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/kernels)
target_compile_definitions(wavelight_scene PRIVATE CL_TARGET_OPENCL_VERSION=120)
target_link_libraries(wavelight_scene PRIVATE OpenCL::OpenCL PkgConfig::EXPAT PkgConfig::ASSIMP)
set_target_properties(wavelight_scene PROPERTIES C_VISIBILITY_PRESET hidden)
wl_target_warnings(wavelight_scene)
target_link_libraries(wavelight PRIVATE wavelight_scene PkgConfig::EXPAT PkgConfig::ASSIMP)

# Transport precompute and reference (Embree 3 ray tracing) in their own object library, so that
# only they see Embree's headers.
find_package(embree 3 CONFIG REQUIRED)
# (The sample patterns, trace/sampling.c, need no Embree: the environment's backgrounds use them
# too, so they are in the library itself.)
add_library(wavelight_precompute OBJECT trace/rays.c trace/aa.c trace/reference.c
  precompute/precompute.c precompute/outputs.c formats/ply_write.c double_product/vertex_view.c)
target_include_directories(wavelight_precompute PRIVATE ${PROJECT_SOURCE_DIR}/include
  ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/kernels)
target_compile_definitions(wavelight_precompute PRIVATE CL_TARGET_OPENCL_VERSION=120)
target_link_libraries(wavelight_precompute PRIVATE OpenCL::OpenCL embree)
set_target_properties(wavelight_precompute PROPERTIES C_VISIBILITY_PRESET hidden)
wl_target_warnings(wavelight_precompute)
target_link_libraries(wavelight PRIVATE wavelight_precompute embree)
