// S4D_VECTOR_CLONES / S4D_WIDE_CLONES: the hot loops (spherical conversion,
// photometric gains, silhouette votes) are plain loops that GCC vectorises,
// compiled for baseline x86-64 (SSE2), for AVX2 and (WIDE) for AVX-512; the
// loader picks one for the machine through an ifunc resolver, so the default
// flags need no -march.
//
// Not under ThreadSanitizer: GCC instruments the resolvers, which the loader
// runs before TSan's runtime is up (a segfault before main()).
#pragma once

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && \
    !defined(__SANITIZE_THREAD__)
#define S4D_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#define S4D_WIDE_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define S4D_VECTOR_CLONES
#define S4D_WIDE_CLONES
#endif
