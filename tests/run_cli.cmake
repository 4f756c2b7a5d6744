# Runs `relight ARGS` in WORKDIR and checks: exit code == EXPECT_RC; stdout matches the regex
# EXPECT_OUT; stderr matches the regex EXPECT_ERR; each file of EXPECT_FILES exists in WORKDIR
# and is not empty (each if given). "@SRC@" in ARGS stands for
# the source tree.
file(REMOVE_RECURSE ${WORKDIR})
file(MAKE_DIRECTORY ${WORKDIR})
string(REPLACE "@SRC@" "$ENV{WL_SOURCE_DIR}" ARGS "${ARGS}")
execute_process(COMMAND ${RELIGHT} ${ARGS} WORKING_DIRECTORY ${WORKDIR}
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("relight ${ARGS}\n--- stdout:\n${out}--- stderr:\n${err}--- exit: ${rc}")
if(NOT rc STREQUAL EXPECT_RC)
  message(FATAL_ERROR "exit code ${rc}, expected ${EXPECT_RC}")
endif()
if(EXPECT_OUT AND NOT out MATCHES "${EXPECT_OUT}")
  message(FATAL_ERROR "stdout does not match: ${EXPECT_OUT}")
endif()
if(EXPECT_ERR AND NOT err MATCHES "${EXPECT_ERR}")
  message(FATAL_ERROR "stderr does not match: ${EXPECT_ERR}")
endif()
foreach(f IN LISTS EXPECT_FILES)
  if(NOT EXISTS "${WORKDIR}/${f}")
    message(FATAL_ERROR "${f} was not written")
  endif()
  file(SIZE "${WORKDIR}/${f}" size)
  if(size EQUAL 0)
    message(FATAL_ERROR "${f} is empty")
  endif()
endforeach()
