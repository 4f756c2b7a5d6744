# OpenCL C sources, in folders by subsystem as lib/ is. Each file is one program, named by its
# file name without the folder. The prelude is prepended to every program, in this order:
# wl_contract.h (the constants the host shares, valid C and OpenCL C), then common.cl.
# They are embedded into the library at build time (cmake/EmbedKernels.cmake).
set(WL_KERNEL_PRELUDE
  ${CMAKE_CURRENT_SOURCE_DIR}/wl_contract.h
  ${CMAKE_CURRENT_SOURCE_DIR}/common.cl
)
set(WL_KERNEL_SOURCES
  ${CMAKE_CURRENT_SOURCE_DIR}/wavelet/haar.cl
  ${CMAKE_CURRENT_SOURCE_DIR}/wavelet/select.cl
  ${CMAKE_CURRENT_SOURCE_DIR}/core/diag.cl
  ${CMAKE_CURRENT_SOURCE_DIR}/double_product/sparse_product.cl
  ${CMAKE_CURRENT_SOURCE_DIR}/sphere/sh.cl
  ${CMAKE_CURRENT_SOURCE_DIR}/triple_product/triple.cl
)
set(WL_KERNELS_EMBEDDED ${CMAKE_CURRENT_BINARY_DIR}/kernels_embedded.c)
string(REPLACE ";" "|" _wl_prelude_arg "${WL_KERNEL_PRELUDE}")
string(REPLACE ";" "|" _wl_sources_arg "${WL_KERNEL_SOURCES}")
add_custom_command(
  OUTPUT ${WL_KERNELS_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -DOUT=${WL_KERNELS_EMBEDDED} "-DPRELUDE=${_wl_prelude_arg}"
          "-DSOURCES=${_wl_sources_arg}" -P ${PROJECT_SOURCE_DIR}/cmake/EmbedKernels.cmake
  DEPENDS ${WL_KERNEL_PRELUDE} ${WL_KERNEL_SOURCES} ${PROJECT_SOURCE_DIR}/cmake/EmbedKernels.cmake
  COMMENT "Embedding OpenCL kernels" VERBATIM)
add_custom_target(wl_kernels_embedded DEPENDS ${WL_KERNELS_EMBEDDED})
set(WL_KERNELS_EMBEDDED ${WL_KERNELS_EMBEDDED} PARENT_SCOPE)

# Offline syntax check (as darktable does): a kernel that does not compile fails the build,
# not the first run. Uses clang's OpenCL front end with the default header and the prelude the
# library prepends; no code generated.
if(WL_CHECK_KERNELS)
  find_program(WL_CLANG NAMES clang clang-14 clang-15 clang-16)
  if(WL_CLANG)
    set(_stamps "")
    set(_includes "")
    foreach(pre IN LISTS WL_KERNEL_PRELUDE)
      list(APPEND _includes -include ${pre})
    endforeach()
    foreach(src IN LISTS WL_KERNEL_SOURCES)
      get_filename_component(name ${src} NAME_WE)
      set(stamp ${CMAKE_CURRENT_BINARY_DIR}/${name}.checked)
      add_custom_command(OUTPUT ${stamp}
        COMMAND ${WL_CLANG} -x cl -cl-std=CL1.2 -Xclang -finclude-default-header -fsyntax-only
                -Werror -Wall ${_includes} ${src}
        COMMAND ${CMAKE_COMMAND} -E touch ${stamp}
        DEPENDS ${src} ${WL_KERNEL_PRELUDE}
        COMMENT "Checking kernel ${name}.cl with clang" VERBATIM)
      list(APPEND _stamps ${stamp})
    endforeach()
    add_custom_target(wl_kernels_check ALL DEPENDS ${_stamps})
  else()
    message(STATUS "clang not found: kernels are not checked offline")
  endif()
endif()
