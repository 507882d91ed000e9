// Register blocks written out by the preprocessor: FOR_ROWS(M, A) expands M(r, A) for
// r = 0 .. BLOCK_ROWS-1 and FOR_COLS(M, R, A) expands M(R, c, A) for c = 0 .. BLOCK_COL4-1, so
// each accumulator is its own variable (acc_<r>_<c>) with no array index at all. Why: on
// lavapipe a register array whose loops the compiler does not fully unroll is moved to
// per-lane scratch memory, and the kernel runs ~14x slower (measured on gemm_vec4 with 8x4
// blocks through loops); named variables cannot take that path.
// BLOCK_ROWS in {1, 2, 4, 8, 16}, BLOCK_COL4 in {1, 2, 4}: -D defines of the shader variant.
#ifndef OFFNET_REGISTER_BLOCK_GLSL
#define OFFNET_REGISTER_BLOCK_GLSL

#if BLOCK_ROWS == 1
#define FOR_ROWS(M, A) M(0, A)
#elif BLOCK_ROWS == 2
#define FOR_ROWS(M, A) M(0, A) M(1, A)
#elif BLOCK_ROWS == 4
#define FOR_ROWS(M, A) M(0, A) M(1, A) M(2, A) M(3, A)
#elif BLOCK_ROWS == 8
#define FOR_ROWS(M, A) M(0, A) M(1, A) M(2, A) M(3, A) M(4, A) M(5, A) M(6, A) M(7, A)
#elif BLOCK_ROWS == 16
#define FOR_ROWS(M, A) M(0, A) M(1, A) M(2, A) M(3, A) M(4, A) M(5, A) M(6, A) M(7, A) \
    M(8, A) M(9, A) M(10, A) M(11, A) M(12, A) M(13, A) M(14, A) M(15, A)
#else
#error "BLOCK_ROWS must be 1, 2, 4, 8 or 16"
#endif

#if BLOCK_COL4 == 1
#define FOR_COLS(M, R, A) M(R, 0, A)
#elif BLOCK_COL4 == 2
#define FOR_COLS(M, R, A) M(R, 0, A) M(R, 1, A)
#elif BLOCK_COL4 == 4
#define FOR_COLS(M, R, A) M(R, 0, A) M(R, 1, A) M(R, 2, A) M(R, 3, A)
#else
#error "BLOCK_COL4 must be 1, 2 or 4"
#endif

#endif
