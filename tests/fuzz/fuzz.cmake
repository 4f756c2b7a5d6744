# The .wlt loader's fuzzing: replay_wlt (always built, in ctest) replays tests/fuzz/corpus through
# the libFuzzer entry point; fuzz_wlt (target only, not built by default) is the libFuzzer binary,
# made with clang when it supports -fsanitize=fuzzer. Run it as docs/TRANSPORT.md describes.
set(_wl_fuzz ${CMAKE_CURRENT_SOURCE_DIR}/fuzz)
add_executable(replay_wlt ${_wl_fuzz}/replay_wlt.c ${_wl_fuzz}/fuzz_wlt.c
  ${PROJECT_SOURCE_DIR}/lib/wlt.c)
target_include_directories(replay_wlt PRIVATE ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(replay_wlt PRIVATE Threads::Threads m)
wl_target_warnings(replay_wlt)
include(CheckCSourceCompiles)
set(CMAKE_REQUIRED_FLAGS "-fsanitize=address,undefined")
set(CMAKE_REQUIRED_LINK_OPTIONS "-fsanitize=address,undefined")
check_c_source_compiles("int main(void) { return 0; }" WL_HAVE_ASAN)
unset(CMAKE_REQUIRED_FLAGS)
unset(CMAKE_REQUIRED_LINK_OPTIONS)
if(WL_HAVE_ASAN AND NOT WL_SANITIZE)
  target_compile_options(replay_wlt PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
  target_link_options(replay_wlt PRIVATE -fsanitize=address,undefined)
endif()
add_test(NAME replay_wlt COMMAND replay_wlt ${_wl_fuzz}/corpus)
set_tests_properties(replay_wlt PROPERTIES ENVIRONMENT "${WL_TEST_ENV}" LABELS "unit;wlt;fuzz")

find_program(WL_FUZZ_CLANG NAMES clang clang-16 clang-15 clang-14)
if(WL_FUZZ_CLANG)
  set(_probe ${CMAKE_CURRENT_BINARY_DIR}/fuzz_probe.c)
  file(WRITE ${_probe} "#include <stdint.h>\n#include <stddef.h>\nint LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) { (void)d; (void)n; return 0; }\n")
  execute_process(COMMAND ${WL_FUZZ_CLANG} -fsanitize=fuzzer ${_probe} -o ${CMAKE_CURRENT_BINARY_DIR}/fuzz_probe
    RESULT_VARIABLE _probe_rc OUTPUT_QUIET ERROR_QUIET)
  if(_probe_rc EQUAL 0)
    set(_out ${CMAKE_CURRENT_BINARY_DIR}/fuzz_wlt)
    add_custom_command(OUTPUT ${_out}
      COMMAND ${WL_FUZZ_CLANG} -std=c11 -g -O1 -fsanitize=fuzzer,address,undefined
              -fno-sanitize-recover=undefined -I${PROJECT_SOURCE_DIR}/lib -I${PROJECT_SOURCE_DIR}/include
              ${_wl_fuzz}/fuzz_wlt.c ${PROJECT_SOURCE_DIR}/lib/wlt.c -o ${_out} -lpthread -lm
      DEPENDS ${_wl_fuzz}/fuzz_wlt.c ${PROJECT_SOURCE_DIR}/lib/wlt.c ${PROJECT_SOURCE_DIR}/lib/wlt.h
      COMMENT "Building the libFuzzer harness fuzz_wlt with clang" VERBATIM)
    add_custom_target(fuzz_wlt DEPENDS ${_out})
  else()
    message(STATUS "clang cannot link -fsanitize=fuzzer: the fuzz_wlt target is not available")
  endif()
endif()
