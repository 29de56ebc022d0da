# Warnings and code-generation flags as INTERFACE targets (as pbrt's pbrt_warnings).
add_library(mocap_warnings INTERFACE)
target_compile_options(mocap_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
  $<$<BOOL:${MOCAP_WERROR}>:-Werror>)

add_library(mocap_codegen INTERFACE)
# Identical floating point everywhere: no FMA contraction that would differ between call sites.
target_compile_options(mocap_codegen INTERFACE -ffp-contract=off $<$<BOOL:${MOCAP_NATIVE}>:-march=native>)
if(MOCAP_FUZZ)
  # Everything instrumented for libFuzzer's coverage; the harnesses link -fsanitize=fuzzer.
  target_compile_options(mocap_codegen INTERFACE -fsanitize=fuzzer-no-link)
endif()
if(MOCAP_SANITIZE)
  target_compile_options(mocap_codegen INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(mocap_codegen INTERFACE -fsanitize=address,undefined)
endif()
