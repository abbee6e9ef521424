# Compiler warnings for rayonet's own targets; RAYONET_WERROR turns them into errors (CI).
function(rayonet_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wcast-align -Woverloaded-virtual)
  if(RAYONET_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
