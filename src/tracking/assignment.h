#pragma once

// Private: globally optimal one-to-one assignment (Hungarian / Kuhn-Munkres, O(n^2 m)), shared by
// the tracker and the tracking evaluation. Few hands per frame, so a dense matrix is fine.

#include <algorithm>
#include <limits>
#include <vector>

namespace rgbdhand::internal {

/// `cost` is rows x cols, row-major. Pairs whose cost is >= `forbidden` may not be matched. Returns,
/// for each row, the matched column or -1. Among all assignments it first maximises the number of
/// allowed pairs, then minimises their total cost (forbidden pairs carry a big-M cost, and big-M
/// pairs are dropped from the result).
inline std::vector<int> SolveAssignment(const std::vector<double>& cost, int rows, int cols, double forbidden) {
  std::vector<int> result(static_cast<size_t>(std::max(rows, 0)), -1);
  if (rows <= 0 || cols <= 0) return result;
  const bool transpose = rows > cols;
  const int n = transpose ? cols : rows;  // n <= m
  const int m = transpose ? rows : cols;
  // Big-M: larger than any sum of allowed costs, so one more allowed pair always wins; kept of the
  // order of the costs (not `forbidden`), or the potentials would lose the costs' precision.
  double allowed_sum = 0;
  for (double c : cost) {
    if (c < forbidden) allowed_sum += std::abs(c);
  }
  const double big = 2 * allowed_sum + 1;
  auto a = [&](int i, int j) {  // 1-based, i in 1..n, j in 1..m
    const double c = transpose ? cost[size_t(j - 1) * size_t(cols) + size_t(i - 1)]
                               : cost[size_t(i - 1) * size_t(cols) + size_t(j - 1)];
    return c < forbidden ? c : big;
  };
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(size_t(n) + 1, 0), v(size_t(m) + 1, 0);
  std::vector<int> p(size_t(m) + 1, 0), way(size_t(m) + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(size_t(m) + 1, inf);
    std::vector<char> used(size_t(m) + 1, 0);
    do {
      used[size_t(j0)] = 1;
      const int i0 = p[size_t(j0)];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[size_t(j)]) continue;
        const double cur = a(i0, j) - u[size_t(i0)] - v[size_t(j)];
        if (cur < minv[size_t(j)]) {
          minv[size_t(j)] = cur;
          way[size_t(j)] = j0;
        }
        if (minv[size_t(j)] < delta) {
          delta = minv[size_t(j)];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[size_t(j)]) {
          u[size_t(p[size_t(j)])] += delta;
          v[size_t(j)] -= delta;
        } else {
          minv[size_t(j)] -= delta;
        }
      }
      j0 = j1;
    } while (p[size_t(j0)] != 0);
    do {
      const int j1 = way[size_t(j0)];
      p[size_t(j0)] = p[size_t(j1)];
      j0 = j1;
    } while (j0 != 0);
  }
  for (int j = 1; j <= m; ++j) {
    const int i = p[size_t(j)];
    if (i == 0) continue;
    const int row = transpose ? j - 1 : i - 1;
    const int col = transpose ? i - 1 : j - 1;
    if (cost[size_t(row) * size_t(cols) + size_t(col)] < forbidden) result[size_t(row)] = col;
  }
  return result;
}

}  // namespace rgbdhand::internal
