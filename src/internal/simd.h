#pragma once

// RGBDHAND_SIMD_CLONES: compile a per-pixel kernel three times, for the x86-64 baseline (SSE2), for
// AVX2 and for AVX-512, and pick the version at load time from the CPU (GCC's target_clones, an
// ifunc). Debian builds for the baseline, so without it the compiler's vectorised loops use 4 float
// lanes where every x86-64 CPU of the last decade has 8 (and server CPUs 16). No clone contracts a
// multiply and an add into an FMA (the AVX-512 target brings FMA with it: kernels.cpp is compiled
// with -ffp-contract=off), so the arithmetic is the same IEEE operations in the same order and all
// clones give bit-identical results (tests/kernels_test.cpp checks the clone the test machine picks
// against scalar references).
//
// Only on GCC for x86-64 (clang's fuzz build and other targets get the plain function).
// Put it on small free functions holding one hot loop, not on functions that get inlined into
// their callers (a clone cannot be inlined).

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define RGBDHAND_SIMD_CLONES [[gnu::target_clones("avx512f", "avx2", "default"), gnu::noinline]]
#else
#define RGBDHAND_SIMD_CLONES
#endif
