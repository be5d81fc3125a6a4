#pragma once

// Visiting the pixels of an 8-bit row that hold one value (or any non-zero value), eight at a time:
// a word of eight pixels none of which matches is passed over with one test, a word of eight that
// all match is visited without a test per pixel. Part masks and availability maps are long runs of
// one or the other, so this visits the same pixels in the same order as the plain loop
//   for (c = begin; c < end; ++c) if (row[c] == value) f(c);
// in a fraction of its tests (tests/byte_scan_test.cpp compares them).

#include <cstdint>
#include <cstring>

namespace rgbdhand::internal {

namespace byte_scan {
inline constexpr uint64_t kOnes = 0x0101010101010101ull;
inline constexpr uint64_t kHighs = 0x8080808080808080ull;
/// Non-zero exactly when some byte of w is zero.
inline uint64_t ZeroBytes(uint64_t w) { return (w - kOnes) & ~w & kHighs; }
inline uint64_t Load(const uint8_t* p) {
  uint64_t w;
  std::memcpy(&w, p, sizeof w);
  return w;
}
}  // namespace byte_scan

/// f(c) for every c in [begin, end) with row[c] == value, in increasing c.
template <class F>
inline void ForEachEqual(const uint8_t* row, int begin, int end, uint8_t value, F&& f) {
  const uint64_t pattern = byte_scan::kOnes * value;
  int c = begin;
  for (; c + 8 <= end; c += 8) {
    const uint64_t x = byte_scan::Load(row + c) ^ pattern;  // zero bytes: the matches
    if (x == 0) {
      for (int i = 0; i < 8; ++i) f(c + i);
    } else if (byte_scan::ZeroBytes(x)) {
      for (int i = 0; i < 8; ++i)
        if (row[c + i] == value) f(c + i);
    }
  }
  for (; c < end; ++c)
    if (row[c] == value) f(c);
}

/// f(c) for every c in [begin, end) with row[c] != 0, in increasing c.
template <class F>
inline void ForEachNonZero(const uint8_t* row, int begin, int end, F&& f) {
  int c = begin;
  for (; c + 8 <= end; c += 8) {
    const uint64_t w = byte_scan::Load(row + c);
    if (w == 0) continue;
    if (!byte_scan::ZeroBytes(w)) {
      for (int i = 0; i < 8; ++i) f(c + i);
    } else {
      for (int i = 0; i < 8; ++i)
        if (row[c + i]) f(c + i);
    }
  }
  for (; c < end; ++c)
    if (row[c]) f(c);
}

}  // namespace rgbdhand::internal
