#pragma once

// Per-pixel and per-point kernels of the hot loops, each compiled for the x86-64 baseline and for
// AVX2 (RGBDHAND_SIMD_CLONES in simd.h; the CPU picks at load time). Plain loops, the same IEEE
// operations in the same order as the scalar reference each states, so every clone gives the same
// result (tests/kernels_test.cpp checks them against that reference).

#include <cstddef>
#include <cstdint>

namespace rgbdhand::internal {

/// Points i < n with |n0 X[i] + n1 Y[i] + n2 Z[i] + off| < tol, in float (RemovePlanes' RANSAC).
int CountNearPlaneF(const float* X, const float* Y, const float* Z, size_t n, float n0, float n1, float n2, float off,
                    float tol);

/// Points i < n with |n0 X[i] + n1 Y[i] + n2 Z[i] - d| <= tol, in double (FitDominantPlane's RANSAC).
int CountNearPlaneD(const double* X, const double* Y, const double* Z, size_t n, double n0, double n1, double n2,
                    double d, double tol);

/// mark[i] = 1 where |n0 X[i] + n1 Y[i] + n2 Z[i] - d| <= tol, else 0; returns how many are marked.
int MarkNearPlaneD(const double* X, const double* Y, const double* Z, size_t n, double n0, double n1, double n2,
                   double d, double tol, uint8_t* mark);

/// One depth row against one plane: e = |float(depth[c]) * (unit * (p0 * xn[c] + row)) + p3|;
/// ds[c] = e when `first`, else min(ds[c], e). c < n.
void PlaneRowDistance(const uint16_t* depth, const float* xn, int n, float unit, float p0, float row, float p3,
                      bool first, float* ds);

/// avail[c] = 0 where ds[c] < lo; returns how many c have lo <= ds[c] < hi. c < n.
int ClearBelowCountBand(const float* ds, int n, float lo, float hi, uint8_t* avail);

/// The smallest depth[c] (c < n) with depth[c] != 0, depth[c] <= limit, excluded[c] == 0 and
/// keep[c] != 0; 65536 when there is none.
int RowMinDepth(const uint16_t* depth, const uint8_t* excluded, const uint8_t* keep, int n, int limit);

}  // namespace rgbdhand::internal
