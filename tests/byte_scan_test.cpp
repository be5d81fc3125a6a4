// ForEachEqual / ForEachNonZero (src/internal/byte_scan.h) against the plain loops they replace:
// the same pixels in the same order, for rows of long runs, of isolated pixels and of noise, for
// every start and end offset (word bodies and remainders), and for the byte values next to the one
// sought (a bit trick that confused 0x7f with 0x80 or a value with its neighbours would show).

#include "internal/byte_scan.h"

#include <cstdint>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace rgbdhand::internal {
namespace {

std::vector<std::vector<uint8_t>> Rows(uint8_t value) {
  cv::RNG rng(11);
  std::vector<std::vector<uint8_t>> rows;
  const uint8_t near[] = {uint8_t(value - 1), uint8_t(value + 1), uint8_t(value ^ 0x80), 0, 255, value};
  for (int kind = 0; kind < 4; ++kind) {
    for (int rep = 0; rep < 8; ++rep) {
      std::vector<uint8_t> row(53);
      for (size_t i = 0; i < row.size(); ++i) {
        switch (kind) {
          case 0: row[i] = near[rng.uniform(0, 6)]; break;                        // noise of close values
          case 1: row[i] = (i / size_t(3 + rep)) % 2 ? value : near[rep % 5]; break;  // runs
          case 2: row[i] = rng.uniform(0, 20) == 0 ? value : near[rep % 5]; break;   // isolated pixels
          default: row[i] = value; break;                                         // all
        }
      }
      rows.push_back(row);
    }
  }
  return rows;
}

TEST(ByteScan, ForEachEqualVisitsWhatThePlainLoopVisits) {
  for (const int v : {0, 1, 2, 127, 128, 200, 254, 255}) {
    const auto value = uint8_t(v);
    for (const auto& row : Rows(value)) {
      const int n = int(row.size());
      for (int begin = 0; begin < 10; ++begin) {
        for (int end = begin; end <= n; end += (end < begin + 20 ? 1 : 7)) {
          std::vector<int> expected, got;
          for (int c = begin; c < end; ++c)
            if (row[size_t(c)] == value) expected.push_back(c);
          ForEachEqual(row.data(), begin, end, value, [&](int c) { got.push_back(c); });
          ASSERT_EQ(got, expected) << "value " << v << " begin " << begin << " end " << end;
        }
      }
    }
  }
}

TEST(ByteScan, ForEachNonZeroVisitsWhatThePlainLoopVisits) {
  for (const int v : {1, 128, 255}) {
    for (const auto& row : Rows(uint8_t(v))) {
      const int n = int(row.size());
      for (int begin = 0; begin < 10; ++begin) {
        for (int end = begin; end <= n; ++end) {
          std::vector<int> expected, got;
          for (int c = begin; c < end; ++c)
            if (row[size_t(c)]) expected.push_back(c);
          ForEachNonZero(row.data(), begin, end, [&](int c) { got.push_back(c); });
          ASSERT_EQ(got, expected) << "begin " << begin << " end " << end;
        }
      }
    }
  }
}

}  // namespace
}  // namespace rgbdhand::internal
