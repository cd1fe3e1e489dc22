// Whether every value of an array is finite, two values at a time (SSE2 included): the OR
// over the values of (biased exponent + 1) has bit 11 set only when some exponent is all
// ones (an infinity or a NaN). std::isfinite with an early exit ran one value at a time:
// about 8% of a 1000-segment plan's time (perf), for its 4 * 10^4 values. The pairs are
// explicit vectors, so the loop stays vectorised where the compiler's vectoriser is off
// (CMakeLists.txt: planning.cpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace quadtraj {

inline bool all_finite(const double* a, std::size_t size) {
    std::uint64_t seen = 0;
    std::size_t i = 0;
#if defined(__GNUC__) || defined(__clang__)
    typedef std::uint64_t Bits __attribute__((vector_size(16)));
    Bits s0{}, s1{};
    for (; i + 4 <= size; i += 4) {
        Bits b0, b1;
        std::memcpy(&b0, a + i, sizeof b0);
        std::memcpy(&b1, a + i + 2, sizeof b1);
        s0 |= ((b0 >> 52) & 0x7ffu) + 1u;
        s1 |= ((b1 >> 52) & 0x7ffu) + 1u;
    }
    s0 |= s1;
    seen = s0[0] | s0[1];
#endif
    for (; i < size; ++i) {
        std::uint64_t bits;
        std::memcpy(&bits, a + i, sizeof bits);
        seen |= ((bits >> 52) & 0x7ffu) + 1u;
    }
    return (seen & 0x800u) == 0;
}

}  // namespace quadtraj
