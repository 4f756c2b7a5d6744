# Fuzzing every loader (docs/RELIABILITY.md). Each target T has a harness tests/fuzz/fuzz_T.c
# (LLVMFuzzerTestOneInput) and a corpus tests/fuzz/corpus/T (seeds, and what fuzzing kept or
# found). Always: replay_T runs the harness over its corpus in ctest (label fuzz; under ASan +
# UBSan in the sanitizer build). With -DWL_FUZZ=ON (clang, tools/fuzz.sh): fuzz_T, the libFuzzer
# binary, the whole library instrumented for coverage and built with ASan + UBSan.
set(_wl_fuzz ${CMAKE_CURRENT_SOURCE_DIR}/fuzz)
# target -> how it links: "formats" (the I/O layer and the format parsers alone: no OpenCL, no
# device), "scene" (the library's and the scene reader's objects), "public" (the shared library).
set(_wl_fuzz_targets wlt:formats journal:formats sh:formats miss:formats scene:public mesh:scene
  env:public)

function(_wl_fuzz_link target how)
  target_include_directories(${target} PRIVATE ${_wl_fuzz} ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/kernels
    ${PROJECT_SOURCE_DIR}/include)
  if(how STREQUAL "public")
    target_link_libraries(${target} PRIVATE wavelight::wavelight m)
  elseif(how STREQUAL "formats")
    wl_link_formats(${target})
  else()
    wl_link_internals(${target})
    if(how STREQUAL "scene")
      target_sources(${target} PRIVATE $<TARGET_OBJECTS:wavelight_scene>)
      target_link_libraries(${target} PRIVATE PkgConfig::EXPAT PkgConfig::ASSIMP)
    endif()
  endif()
  wl_target_warnings(${target})
endfunction()

foreach(_entry IN LISTS _wl_fuzz_targets)
  string(REPLACE ":" ";" _pair ${_entry})
  list(GET _pair 0 _t)
  list(GET _pair 1 _how)
  add_executable(replay_${_t} ${_wl_fuzz}/replay.c ${_wl_fuzz}/fuzz_${_t}.c)
  _wl_fuzz_link(replay_${_t} ${_how})
  add_test(NAME replay_${_t} COMMAND replay_${_t} ${_wl_fuzz}/corpus/${_t})
  set(_env ${WL_TEST_ENV})
  list(FILTER _env EXCLUDE REGEX "^LSAN_OPTIONS=")
  list(APPEND _env "LSAN_OPTIONS=suppressions=${_wl_fuzz}/lsan.supp:print_suppressions=0")
  if(_t STREQUAL "env")
    list(APPEND _env "ASAN_OPTIONS=fast_unwind_on_malloc=0") # see tests/fuzz/lsan.supp
  endif()
  set_tests_properties(replay_${_t} PROPERTIES ENVIRONMENT "${_env}" LABELS "unit;fuzz"
    TIMEOUT 600)
  if(WL_FUZZ)
    add_executable(fuzz_${_t} ${_wl_fuzz}/fuzz_${_t}.c)
    _wl_fuzz_link(fuzz_${_t} ${_how})
    target_link_options(fuzz_${_t} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()
