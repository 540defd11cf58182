#pragma once
// Kernels built twice, for AVX2 and for the baseline x86-64 target, the copy picked at load
// time (GCC's and Clang's target_clones, an ifunc resolver). Their helpers are always inlined,
// so that each copy gets them built for its own target: a helper called across the copies
// would pass 32-byte vectors with the other copy's ABI (at -O0, `make asan`, that happened
// with a lambda in sgm.cpp and gave garbage pointers). ThreadSanitizer's runtime is not up yet
// when resolvers run (its build crashed at start): there, only the default copy is built.

#define MINEMAP_INLINE [[gnu::always_inline]] inline
#if defined(__SANITIZE_THREAD__)
#define MINEMAP_CLONES
#else
#define MINEMAP_CLONES __attribute__((target_clones("avx2", "default")))
#endif
