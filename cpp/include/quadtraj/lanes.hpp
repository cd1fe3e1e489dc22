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

// Three or four axes in one 32-byte vector, for code compiled for AVX (node_system_wide.hpp
// dispatches to it at run time); elsewhere the compiler splits each operation into two
// SSE2 ones. Loads and stores touch the first N lanes alone, and each lane rounds as the
// scalar operation does, so the results are the same bits as pairs and single axes.
typedef double Quad __attribute__((vector_size(32)));
typedef long long QuadBits __attribute__((vector_size(32)));
template <int N>
struct Wide {
    static_assert(N == 3 || N == 4, "three or four lanes");
    Quad v;
};
template <int N>
inline Wide<N> load(const double* p, Wide<N>) {
    if constexpr (N == 4) {
        Quad v;
        std::memcpy(&v, p, sizeof v);
        return {v};
    } else {
        return {Quad{p[0], p[1], p[2], 0.0}};
    }
}
template <int N>
inline void store(double* p, Wide<N> w) {
    if constexpr (N == 4) {
        std::memcpy(p, &w.v, sizeof w.v);
    } else {
        p[0] = w.v[0];
        p[1] = w.v[1];
        p[2] = w.v[2];
    }
}
// loads and stores of rows padded to four lanes (the solvers' own buffers): all four
template <int N>
inline Wide<N> load_padded(const double* p, Wide<N>) {
    Quad v;
    std::memcpy(&v, p, sizeof v);
    return {v};
}
template <int N>
inline void store_padded(double* p, Wide<N> w) {
    std::memcpy(p, &w.v, sizeof w.v);
}
template <int N>
inline Wide<N> magnitude(Wide<N> w) {
    constexpr long long keep = 0x7fffffffffffffffLL;
    return {reinterpret_cast<Quad>(reinterpret_cast<QuadBits>(w.v) & QuadBits{keep, keep, keep, keep})};
}
template <int N>
inline Wide<N> larger(Wide<N> a, Wide<N> b) {
    return {a.v < b.v ? b.v : a.v};
}
template <int N>
constexpr int width(Wide<N>) {
    return N;
}
template <int N>
inline double lane(Wide<N> w, int i) {
    return w.v[i];
}
template <int N> inline Wide<N> operator+(Wide<N> a, Wide<N> b) { return {a.v + b.v}; }
template <int N> inline Wide<N> operator-(Wide<N> a, Wide<N> b) { return {a.v - b.v}; }
template <int N> inline Wide<N> operator*(Wide<N> a, Wide<N> b) { return {a.v * b.v}; }
template <int N> inline Wide<N> operator/(Wide<N> a, Wide<N> b) { return {a.v / b.v}; }
template <int N> inline Wide<N> operator*(double s, Wide<N> a) { return {s * a.v}; }
template <int N> inline Wide<N> operator*(Wide<N> a, double s) { return {a.v * s}; }
template <int N> inline Wide<N> operator+(Wide<N> a, double s) { return {a.v + s}; }
template <int N> inline Wide<N>& operator+=(Wide<N>& a, Wide<N> b) { return a = a + b; }
template <int N> inline Wide<N>& operator-=(Wide<N>& a, Wide<N> b) { return a = a - b; }
template <int N> inline Wide<N>& operator*=(Wide<N>& a, double s) { return a = a * s; }
#endif

#ifdef QUADTRAJ_PAIRED_LANES
inline Pair load_padded(const double* p, Pair v) { return load(p, v); }
inline void store_padded(double* p, Pair v) { store(p, v); }
#endif
inline double load(const double* p, double) { return *p; }
inline double load_padded(const double* p, double) { return *p; }
inline void store_padded(double* p, double v) { *p = v; }
inline void store(double* p, double v) { *p = v; }
inline double magnitude(double v) { return std::fabs(v); }
inline double larger(double a, double b) { return std::max(a, b); }
constexpr int width(double) { return 1; }
inline double lane(double v, int) { return v; }

// f(V{}, d) for the axes d .. d + width(V) - 1 of D axes: pairs, then a single one; with
// WideLanes, fours first and three at once.
template <bool WideLanes = false, class F>
inline void for_lanes(int D, F&& f) {
    int d = 0;
#ifdef QUADTRAJ_PAIRED_LANES
    if constexpr (WideLanes) {
        for (; d + 4 <= D; d += 4) f(Wide<4>{}, d);
        if (D - d == 3) return f(Wide<3>{}, d);
    }
    for (; d + 2 <= D; d += 2) f(Pair{}, d);
#endif
    for (; d < D; ++d) f(0.0, d);
}

}  // namespace quadtraj::detail
