// The SIMD kernels (src/internal/kernels.h) against plain scalar references: whichever clone this
// machine's CPU picks (AVX-512, AVX2 or the baseline) must give exactly the reference's result, for
// every length (vector bodies and remainders) and for values on both sides of, and exactly at, the
// thresholds.

#include "internal/kernels.h"

#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace rgbdhand::internal {
namespace {

constexpr int kMaxLength = 70;  // several AVX2 bodies plus every remainder

TEST(Kernels, CountNearPlaneFloatMatchesTheScalarCount) {
  cv::RNG rng(7);
  for (int n = 0; n <= kMaxLength; ++n) {
    std::vector<float> x(static_cast<size_t>(n)), y(static_cast<size_t>(n)), z(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      x[size_t(i)] = rng.uniform(-2.f, 2.f);
      y[size_t(i)] = rng.uniform(-0.06f, 0.06f);  // many points near a y = 0 plane
      z[size_t(i)] = rng.uniform(0.5f, 8.f);
    }
    if (n > 3) y[3] = 0.03f;  // exactly at the tolerance: not counted (strict)
    const float n0 = 0.01f, n1 = 0.9999f, n2 = -0.005f, off = 0.002f, tol = 0.03f;
    int expected = 0;
    for (int i = 0; i < n; ++i)
      expected += std::fabs(n0 * x[size_t(i)] + n1 * y[size_t(i)] + n2 * z[size_t(i)] + off) < tol ? 1 : 0;
    EXPECT_EQ(CountNearPlaneF(x.data(), y.data(), z.data(), size_t(n), n0, n1, n2, off, tol), expected) << "n " << n;
  }
}

TEST(Kernels, CountAndMarkNearPlaneDoubleMatchTheScalarTest) {
  cv::RNG rng(8);
  for (int n = 0; n <= kMaxLength; ++n) {
    std::vector<double> x(static_cast<size_t>(n)), y(static_cast<size_t>(n)), z(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      x[size_t(i)] = rng.uniform(-2.0, 2.0);
      y[size_t(i)] = rng.uniform(-1.0, 1.0);
      z[size_t(i)] = rng.uniform(1.98, 2.02);  // about half near the plane z = 2
    }
    if (n > 5) z[5] = 2.015;  // at the tolerance (<=) up to rounding: the same decision both ways
    int expected = 0;
    for (int i = 0; i < n; ++i)
      expected += std::abs(0.0 * x[size_t(i)] + 0.0 * y[size_t(i)] + 1.0 * z[size_t(i)] - 2.0) <= 0.015 ? 1 : 0;
    EXPECT_EQ(CountNearPlaneD(x.data(), y.data(), z.data(), size_t(n), 0.0, 0.0, 1.0, 2.0, 0.015), expected)
        << "n " << n;
    // The same test, marking the points.
    std::vector<uint8_t> mark(static_cast<size_t>(n), 7), want(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) want[size_t(i)] = std::abs(z[size_t(i)] - 2.0) <= 0.015 ? 1 : 0;
    EXPECT_EQ(MarkNearPlaneD(x.data(), y.data(), z.data(), size_t(n), 0.0, 0.0, 1.0, 2.0, 0.015, mark.data()), expected)
        << "n " << n;
    EXPECT_EQ(mark, want) << "n " << n;
  }
}

TEST(Kernels, PlaneRowDistanceAndTheBandMatchTheScalarLoops) {
  cv::RNG rng(9);
  for (int n = 1; n <= kMaxLength; ++n) {
    std::vector<uint16_t> depth(static_cast<size_t>(n));
    std::vector<float> xn(static_cast<size_t>(n)), ds(static_cast<size_t>(n)), expected(static_cast<size_t>(n));
    for (int c = 0; c < n; ++c) {
      depth[size_t(c)] = uint16_t(c % 7 == 0 ? 0 : rng.uniform(500, 8000));
      xn[size_t(c)] = float((c - n / 2.0) / 365.0);
    }
    const float unit = 0.001f;
    // Two planes: the first writes, the second keeps the smaller distance.
    const float planes[2][3] = {{0.02f, 0.45f, -0.8f}, {-0.01f, -0.3f, 1.1f}};
    for (int k = 0; k < 2; ++k) {
      const float p0 = planes[k][0], row = planes[k][1], p3 = planes[k][2];
      for (int c = 0; c < n; ++c) {
        const float e = std::fabs(float(depth[size_t(c)]) * (unit * (p0 * xn[size_t(c)] + row)) + p3);
        expected[size_t(c)] = k == 0 ? e : std::min(expected[size_t(c)], e);
      }
      PlaneRowDistance(depth.data(), xn.data(), n, unit, p0, row, p3, k == 0, ds.data());
    }
    for (int c = 0; c < n; ++c) ASSERT_EQ(ds[size_t(c)], expected[size_t(c)]) << "n " << n << " c " << c;

    // The band test on those distances, with thresholds at some of the values themselves.
    const float lo = ds[size_t(n / 2)], hi = lo + 0.3f;
    std::vector<uint8_t> avail(static_cast<size_t>(n)), want(static_cast<size_t>(n));
    int band = 0;
    for (int c = 0; c < n; ++c) {
      avail[size_t(c)] = want[size_t(c)] = uint8_t(c % 3 ? 255 : 0);
      if (ds[size_t(c)] < lo) want[size_t(c)] = 0;
      band += ds[size_t(c)] >= lo && ds[size_t(c)] < hi;
    }
    EXPECT_EQ(ClearBelowCountBand(ds.data(), n, lo, hi, avail.data()), band) << "n " << n;
    EXPECT_EQ(avail, want) << "n " << n;
  }
}

TEST(Kernels, RowMinDepthSkipsInvalidExcludedAndUnkeptPixels) {
  cv::RNG rng(10);
  for (int n = 1; n <= kMaxLength; ++n) {
    std::vector<uint16_t> depth(static_cast<size_t>(n));
    std::vector<uint8_t> excluded(static_cast<size_t>(n)), keep(static_cast<size_t>(n));
    for (int c = 0; c < n; ++c) {
      depth[size_t(c)] = uint16_t(rng.uniform(0, 4) == 0 ? 0 : rng.uniform(300, 60000));
      excluded[size_t(c)] = uint8_t(rng.uniform(0, 5) == 0 ? 255 : 0);
      keep[size_t(c)] = uint8_t(rng.uniform(0, 6) == 0 ? 0 : 1);
    }
    for (const int limit : {65535, 20000, 300}) {
      int expected = 65536;
      for (int c = 0; c < n; ++c) {
        const int d = depth[size_t(c)];
        if (d != 0 && d <= limit && !excluded[size_t(c)] && keep[size_t(c)]) expected = std::min(expected, d);
      }
      EXPECT_EQ(RowMinDepth(depth.data(), excluded.data(), keep.data(), n, limit), expected)
          << "n " << n << " limit " << limit;
    }
  }
  // Nothing usable: 65536.
  const uint16_t d[3] = {0, 500, 700};
  const uint8_t ex[3] = {0, 255, 0}, keep[3] = {1, 1, 0};
  EXPECT_EQ(RowMinDepth(d, ex, keep, 3, 65535), 65536);
}

}  // namespace
}  // namespace rgbdhand::internal
