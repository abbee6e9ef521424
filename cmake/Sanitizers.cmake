# RAYONET_SANITIZE builds everything with AddressSanitizer and UndefinedBehaviorSanitizer.
if(RAYONET_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # GCC 12 reports false maybe-uninitialized warnings inside libstdc++ under ASan.
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()

# Gives an executable the sanitizer defaults of cmake/sanitizer_defaults.cpp (leak
# suppressions for PoCL's LLVM) in the sanitizer build; does nothing otherwise.
function(rayonet_sanitizer_defaults target)
  if(RAYONET_SANITIZE)
    target_sources(${target} PRIVATE "${PROJECT_SOURCE_DIR}/cmake/sanitizer_defaults.cpp")
  endif()
endfunction()
