# RAYONET_SANITIZE builds everything with AddressSanitizer and UndefinedBehaviorSanitizer.
if(RAYONET_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(RAYONET_SANITIZE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12 reports false maybe-uninitialized warnings inside libstdc++ under ASan.
  add_compile_options(-Wno-maybe-uninitialized)
endif()
