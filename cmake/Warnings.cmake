# Warnings and code-generation flags as INTERFACE targets (as pbrt's pbrt_warnings).
add_library(mocap_warnings INTERFACE)
target_compile_options(mocap_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
  $<$<BOOL:${MOCAP_WERROR}>:-Werror>)

add_library(mocap_codegen INTERFACE)
# Identical floating point everywhere: no FMA contraction that would differ between call sites.
target_compile_options(mocap_codegen INTERFACE -ffp-contract=off $<$<BOOL:${MOCAP_NATIVE}>:-march=native>)
# With MOCAP_FUZZ, the sources that hold the parsers (mocap_add_library's FUZZED) and the
# harnesses are instrumented for libFuzzer's coverage (mocap_fuzz_coverage); the numeric code the
# tests run hardest is not, so the sanitized suite that shares the build pays little for it. The
# harnesses link -fsanitize=fuzzer.
add_library(mocap_fuzz_coverage INTERFACE)
if(MOCAP_FUZZ)
  target_compile_options(mocap_fuzz_coverage INTERFACE -fsanitize=fuzzer-no-link)
endif()
if(MOCAP_SANITIZE)
  target_compile_options(mocap_codegen INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  target_link_options(mocap_codegen INTERFACE -fsanitize=address,undefined)
endif()
