// Two axes at a time: the value types of the solvers' per-axis arithmetic.
//
// The axes of a problem share their matrix, so the right sides, coefficients and checks of
// the node system are the same operations on every axis. `Pair` holds two axes in one
// SSE2 register (part of the x86-64 baseline; GCC and Clang vector extensions elsewhere),
// and each lane of a Pair operation rounds exactly as the scalar operation does, so the
// results are the same bits as axis-by-axis arithmetic. `for_lanes` visits the axes of a
// problem two at a time, the last odd one as a plain double.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>

namespace quadtraj::detail {

#if defined(__GNUC__) || defined(__clang__)
#define QUADTRAJ_PAIRED_LANES 1
typedef double Pair __attribute__((vector_size(16)));
typedef long long PairBits __attribute__((vector_size(16)));

inline Pair load(const double* p, Pair) {
    Pair v;
    std::memcpy(&v, p, sizeof v);
    return v;
}
inline void store(double* p, Pair v) { std::memcpy(p, &v, sizeof v); }
inline Pair magnitude(Pair v) {
    constexpr long long keep = 0x7fffffffffffffffLL;  // every bit but the sign, as fabs
    return reinterpret_cast<Pair>(reinterpret_cast<PairBits>(v) & PairBits{keep, keep});
}
inline Pair larger(Pair a, Pair b) { return a < b ? b : a; }  // std::max lane by lane
constexpr int width(Pair) { return 2; }
inline double lane(Pair v, int i) { return v[i]; }
#endif

inline double load(const double* p, double) { return *p; }
inline void store(double* p, double v) { *p = v; }
inline double magnitude(double v) { return std::fabs(v); }
inline double larger(double a, double b) { return std::max(a, b); }
constexpr int width(double) { return 1; }
inline double lane(double v, int) { return v; }

// f(V{}, d) for the axes d .. d + width(V) - 1 of D axes: pairs, then a single one.
template <class F>
inline void for_lanes(int D, F&& f) {
    int d = 0;
#ifdef QUADTRAJ_PAIRED_LANES
    for (; d + 2 <= D; d += 2) f(Pair{}, d);
#endif
    for (; d < D; ++d) f(0.0, d);
}

}  // namespace quadtraj::detail
