// The transforms of Winograd F(m x m, 3x3) (Lavin & Gray, points 0, +-1 (and +-2 for m = 4), inf)
// as 1-D macros over n = m + 2 values: WINOGRAD_BT(OUT, IN) writes OUT(0..n-1) = B^T IN, and
// WINOGRAD_AT(OUT, IN) writes OUT(0..m-1) = A^T IN, where IN(k) and OUT(k) are expressions the
// caller defines (a column or a row of a tile). A 2-D transform applies one to every column, then
// to every row. -DOUT_TILE=4 selects F(4x4, 3x3); the default is F(2x2, 3x3).
#ifndef OFFNET_WINOGRAD_TRANSFORMS_GLSL
#define OFFNET_WINOGRAD_TRANSFORMS_GLSL
#ifndef OUT_TILE
#define OUT_TILE 2
#endif
#if OUT_TILE == 2
#define IN_TILE 4
// B^T = [1 0 -1 0; 0 1 1 0; 0 -1 1 0; 0 1 0 -1]: adds only.
#define WINOGRAD_BT(OUT, IN)         \
    OUT(0) = IN(0) - IN(2);          \
    OUT(1) = IN(1) + IN(2);          \
    OUT(2) = IN(2) - IN(1);          \
    OUT(3) = IN(1) - IN(3);
// A^T = [1 1 1 0; 0 1 -1 -1].
#define WINOGRAD_AT(OUT, IN)         \
    OUT(0) = IN(0) + IN(1) + IN(2);  \
    OUT(1) = IN(1) - IN(2) - IN(3);
#elif OUT_TILE == 4
#define IN_TILE 6
// B^T = [4 0 -5 0 1 0; 0 -4 -4 1 1 0; 0 4 -4 -1 1 0; 0 -2 -1 2 1 0; 0 2 -1 -2 1 0; 0 4 0 -5 0 1].
#define WINOGRAD_BT(OUT, IN)                                   \
    OUT(0) = 4.0 * IN(0) - 5.0 * IN(2) + IN(4);                \
    OUT(1) = IN(3) + IN(4) - 4.0 * (IN(1) + IN(2));            \
    OUT(2) = IN(4) - IN(3) + 4.0 * (IN(1) - IN(2));            \
    OUT(3) = IN(4) - IN(2) + 2.0 * (IN(3) - IN(1));            \
    OUT(4) = IN(4) - IN(2) + 2.0 * (IN(1) - IN(3));            \
    OUT(5) = 4.0 * IN(1) - 5.0 * IN(3) + IN(5);
// A^T = [1 1 1 1 1 0; 0 1 -1 2 -2 0; 0 1 1 4 4 0; 0 1 -1 8 -8 1].
#define WINOGRAD_AT(OUT, IN)                                   \
    OUT(0) = IN(0) + (IN(1) + IN(2)) + (IN(3) + IN(4));        \
    OUT(1) = (IN(1) - IN(2)) + 2.0 * (IN(3) - IN(4));          \
    OUT(2) = (IN(1) + IN(2)) + 4.0 * (IN(3) + IN(4));          \
    OUT(3) = (IN(1) - IN(2)) + 8.0 * (IN(3) - IN(4)) + IN(5);
#else
#error "OUT_TILE must be 2 or 4"
#endif
#endif
