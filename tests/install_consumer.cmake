# Installs the build tree into a temporary prefix, then builds and runs tests/consumer against
# it twice: with find_package(wavelight CONFIG) and with pkg-config.
# -DBUILD=<build dir> -DSRC=<source dir> -DWORK=<scratch dir> -DCC=<C compiler> -DSANITIZE=ON|OFF
file(REMOVE_RECURSE ${WORK})
# A sanitized library needs its runtime loaded first, so the consumer is sanitized too.
set(san_flags "")
if(SANITIZE)
  set(san_flags -fsanitize=address,undefined)
endif()
set(prefix ${WORK}/prefix)
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message("${out}")
endfunction()
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${prefix})
foreach(f include/wavelight.h lib/cmake/wavelight/wavelightConfig.cmake lib/pkgconfig/wavelight.pc
    share/wavelight/report.py)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "install did not produce ${f}")
  endif()
endforeach()

# 1. CMake package.
run(${CMAKE_COMMAND} -S ${SRC}/tests/consumer -B ${WORK}/cmake-build -DCMAKE_PREFIX_PATH=${prefix}
    -DCMAKE_C_COMPILER=${CC} "-DCMAKE_C_FLAGS=${san_flags}" "-DCMAKE_EXE_LINKER_FLAGS=${san_flags}")
run(${CMAKE_COMMAND} --build ${WORK}/cmake-build)
run(${WORK}/cmake-build/consumer)

# 2. pkg-config.
set(ENV{PKG_CONFIG_PATH} ${prefix}/lib/pkgconfig)
execute_process(COMMAND pkg-config --cflags --libs wavelight OUTPUT_VARIABLE flags
  OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "pkg-config does not know wavelight")
endif()
separate_arguments(flags UNIX_COMMAND "${flags}")
run(${CC} -std=c11 -Wall -Werror ${san_flags} ${SRC}/tests/consumer/consumer.c ${flags}
    -Wl,-rpath,${prefix}/lib -o ${WORK}/consumer-pc)
run(${WORK}/consumer-pc)
