// Whether every value of an array is finite, in a loop the compiler vectorises (SSE2
// included): the OR over the values of (biased exponent + 1) has bit 11 set only when some
// exponent is all ones (an infinity or a NaN). std::isfinite with an early exit ran one
// value at a time: about 8% of a 1000-segment plan's time (perf), for its 4 * 10^4 values.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace quadtraj {

inline bool all_finite(const double* a, std::size_t size) {
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < size; ++i) {
        std::uint64_t bits;
        std::memcpy(&bits, a + i, sizeof bits);
        seen |= ((bits >> 52) & 0x7ffu) + 1u;
    }
    return (seen & 0x800u) == 0;
}

}  // namespace quadtraj
