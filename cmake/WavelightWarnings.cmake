# Warnings for wavelight's own targets only (never for dependencies' headers).
function(wl_target_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wshadow -Wno-unused-parameter)
  if(WL_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
