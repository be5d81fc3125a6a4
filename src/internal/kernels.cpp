// See kernels.h. Compiled with -O3 -fno-trapping-math (CMakeLists.txt) so that each loop vectorises;
// no -ffast-math: no reassociation, so the clones agree bit for bit.

#include "internal/kernels.h"

#include <algorithm>
#include <cmath>

#include "internal/simd.h"

namespace rgbdhand::internal {

RGBDHAND_SIMD_CLONES
int CountNearPlaneF(const float* X, const float* Y, const float* Z, size_t n, float n0, float n1, float n2, float off,
                    float tol) {
  int k = 0;
  for (size_t i = 0; i < n; ++i) k += std::fabs(n0 * X[i] + n1 * Y[i] + n2 * Z[i] + off) < tol ? 1 : 0;
  return k;
}

RGBDHAND_SIMD_CLONES
int CountNearPlaneD(const double* X, const double* Y, const double* Z, size_t n, double n0, double n1, double n2,
                    double d, double tol) {
  // Counted in a 64-bit integer, as wide as a double lane: the compiler turns the compare's mask into
  // a vector count (a double sum would be added lane by lane in order, without reassociation).
  int64_t k = 0;
  for (size_t i = 0; i < n; ++i) k += std::abs(n0 * X[i] + n1 * Y[i] + n2 * Z[i] - d) <= tol ? 1 : 0;
  return static_cast<int>(k);
}

RGBDHAND_SIMD_CLONES
int MarkNearPlaneD(const double* X, const double* Y, const double* Z, size_t n, double n0, double n1, double n2,
                   double d, double tol, uint8_t* mark) {
  int k = 0;
  for (size_t i = 0; i < n; ++i) {
    const bool near = std::abs(n0 * X[i] + n1 * Y[i] + n2 * Z[i] - d) <= tol;
    mark[i] = near ? uint8_t{1} : uint8_t{0};
    k += near ? 1 : 0;
  }
  return k;
}

RGBDHAND_SIMD_CLONES
void PlaneRowDistance(const uint16_t* depth, const float* xn, int n, float unit, float p0, float row, float p3,
                      bool first, float* ds) {
  if (first) {
    for (int c = 0; c < n; ++c) ds[c] = std::fabs(static_cast<float>(depth[c]) * (unit * (p0 * xn[c] + row)) + p3);
  } else {
    for (int c = 0; c < n; ++c)
      ds[c] = std::min(ds[c], std::fabs(static_cast<float>(depth[c]) * (unit * (p0 * xn[c] + row)) + p3));
  }
}

RGBDHAND_SIMD_CLONES
int ClearBelowCountBand(const float* ds, int n, float lo, float hi, uint8_t* avail) {
  int band = 0;
  for (int c = 0; c < n; ++c) {
    avail[c] = ds[c] < lo ? uint8_t{0} : avail[c];
    band += static_cast<int>(ds[c] >= lo) & static_cast<int>(ds[c] < hi);
  }
  return band;
}

RGBDHAND_SIMD_CLONES
int RowMinDepth(const uint16_t* depth, const uint8_t* excluded, const uint8_t* keep, int n, int limit) {
  int row_min = 65536;
  for (int c = 0; c < n; ++c) {
    const int dv = depth[c];
    const bool ok = (dv != 0) & (dv <= limit) & (excluded[c] == 0) & (keep[c] != 0);
    row_min = std::min(row_min, ok ? dv : 65536);
  }
  return row_min;
}

}  // namespace rgbdhand::internal
