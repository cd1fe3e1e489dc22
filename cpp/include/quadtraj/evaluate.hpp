// Evaluation of a piecewise polynomial (ascending powers of local time) and the exact
// gradient of the minimum-derivative cost with respect to the piece durations.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <vector>

namespace quadtraj {

// What an evaluation found besides the values: the first time outside the range (NaN
// counts as outside), the first time that is not finite, and the first sample whose value
// is not finite (indices, or -1).
struct EvaluationFlags {
    std::ptrdiff_t first_outside = -1;
    std::ptrdiff_t first_bad_time = -1;
    std::ptrdiff_t first_nonfinite = -1;
};

namespace detail {

// One sample: derivative k of the piece `c` at local time tau, by Horner's rule on the
// coefficients of the derivative (fall[j] = j! / (j - k)!).
template <int DD, bool VALUE>
inline void horner(const double* c, const double* fall, int K, int Drt, int k, double tau, double* o) {
    const int D = DD > 0 ? DD : Drt;
    if (VALUE) {
        for (int d = 0; d < D; ++d) o[d] = c[(K - 1) * D + d];
        for (int j = K - 2; j >= 0; --j)
            for (int d = 0; d < D; ++d) o[d] = o[d] * tau + c[j * D + d];
    } else {
        for (int d = 0; d < D; ++d) o[d] = fall[K - 1] * c[(K - 1) * D + d];
        for (int j = K - 2; j >= k; --j)
            for (int d = 0; d < D; ++d) o[d] = o[d] * tau + fall[j] * c[j * D + d];
    }
}

template <int DD, bool VALUE>
EvaluationFlags evaluate_fixed(const double* breaks, std::size_t M, const double* coef, int K, int Drt,
                               const double* t, std::size_t N, int k, bool hold, double* out) {
    const int D = DD > 0 ? DD : Drt;
    double fall[64];
    for (int j = 0; j < K; ++j) {
        double f = 1.0;
        for (int i = 0; i < k; ++i) f *= static_cast<double>(j - i);
        fall[j] = j >= k ? f : 0.0;
    }
    EvaluationFlags flags;
    const double t0 = breaks[0], t1 = breaks[M];
    std::size_t piece = 0;
    for (std::size_t n = 0; n < N; ++n) {
        double tt = t[n];
        double* o = out + n * D;
        if (!(tt >= t0 && tt <= t1)) {  // outside, or NaN
            if (flags.first_outside < 0) flags.first_outside = static_cast<std::ptrdiff_t>(n);
            if (flags.first_bad_time < 0 && !std::isfinite(tt)) flags.first_bad_time = static_cast<std::ptrdiff_t>(n);
            if (hold && (tt < t0 || tt > t1)) {
                if (k > 0) {
                    std::fill(o, o + D, 0.0);
                    continue;
                }
                tt = tt < t0 ? t0 : t1;
            }
        }
        // sorted times walk forward from the previous piece; others search
        if (!(tt >= breaks[piece] && (piece + 1 == M || tt < breaks[piece + 1]))) {
            if (piece + 2 < M && tt >= breaks[piece + 1] && tt < breaks[piece + 2]) {
                ++piece;
            } else {
                const double* it = std::upper_bound(breaks, breaks + M + 1, tt);
                std::ptrdiff_t i = (it - breaks) - 1;
                piece = static_cast<std::size_t>(std::clamp<std::ptrdiff_t>(i, 0, static_cast<std::ptrdiff_t>(M) - 1));
            }
        }
        if (k >= K) {
            std::fill(o, o + D, 0.0);
            continue;
        }
        horner<DD, VALUE>(coef + piece * K * D, fall, K, D, k, tt - breaks[piece], o);
    }
    for (std::size_t i = 0; i < N * static_cast<std::size_t>(D); ++i)
        if (!std::isfinite(out[i])) {
            flags.first_nonfinite = static_cast<std::ptrdiff_t>(i / static_cast<std::size_t>(D));
            break;
        }
    return flags;
}

template <bool VALUE>
EvaluationFlags evaluate_value_or_derivative(const double* breaks, std::size_t M, const double* coef, int K,
                                             int D, const double* t, std::size_t N, int k, bool hold,
                                             double* out) {
    switch (D) {  // the usual axis counts get unrolled loops
        case 1: return evaluate_fixed<1, VALUE>(breaks, M, coef, K, D, t, N, k, hold, out);
        case 3: return evaluate_fixed<3, VALUE>(breaks, M, coef, K, D, t, N, k, hold, out);
        case 4: return evaluate_fixed<4, VALUE>(breaks, M, coef, K, D, t, N, k, hold, out);
        default: return evaluate_fixed<0, VALUE>(breaks, M, coef, K, D, t, N, k, hold, out);
    }
}

}  // namespace detail

// Piece i covers [breaks[i], breaks[i+1]); the last piece also its right end, and times
// outside the range use the first or last piece (extrapolation). With `hold`, times
// outside are clamped to the range and every derivative k > 0 is zero there. K <= 64
// coefficients a piece. The flags report the first time outside the range (NaN counts
// as outside) and the first non-finite value.
inline EvaluationFlags evaluate_piecewise(const double* breaks, std::size_t M, const double* coef, int K,
                                          int D, const double* t, std::size_t N, int k, bool hold,
                                          double* out) {
    if (k == 0) return detail::evaluate_value_or_derivative<true>(breaks, M, coef, K, D, t, N, k, hold, out);
    return detail::evaluate_value_or_derivative<false>(breaks, M, coef, K, D, t, N, k, hold, out);
}

namespace detail {

// duration_gradient for order R (the loops' bounds known at compile time)
template <int R>
void duration_gradient_fixed(const double* durations, std::size_t M, const double* coef, int D, const double* N,
                             double* out) {
    constexpr int K = 2 * R;
    double q0[K][K] = {}, a[K], na[K] = {};
    auto fall = [](int j, int k) {
        double f = 1.0;
        for (int i = 0; i < k; ++i) f *= static_cast<double>(j - i);
        return f;
    };
    for (int j = R; j < K; ++j)
        for (int l = R; l < K; ++l) q0[j][l] = fall(j, R) * fall(l, R) / (j + l - 2 * R + 1);
    for (std::size_t p = 0; p < M; ++p) {
        const double T = durations[p];
        double g = 0.0;
        for (int d = 0; d < D; ++d) {
            double s = 1.0;
            for (int j = 0; j < K; ++j) {
                a[j] = coef[(p * K + j) * D + d] * s;
                s *= T;
            }
            // the sums run over l in order for every j, the j side by side (independent
            // chains for the processor; the same rounding as one j after the other)
            // only rows R .. K-1 of N a enter a^T Q0 N a (Q0 is zero below R)
            for (int j = R; j < K; ++j) na[j] = 0.0;
            for (int l = 0; l < K; ++l)
                for (int j = R; j < K; ++j) na[j] += N[j * K + l] * a[l];
            double qa[K] = {}, qn[K] = {};
            for (int l = R; l < K; ++l)
                for (int j = R; j < K; ++j) {
                    qa[j] += q0[j][l] * a[l];
                    qn[j] += q0[j][l] * na[l];
                }
            double aqa = 0.0, aqn = 0.0;
            for (int j = R; j < K; ++j) {
                aqa += a[j] * qa[j];
                aqn += a[j] * qn[j];
            }
            g += (1 - 2 * R) * aqa + 2.0 * aqn;
        }
        out[p] = g * std::pow(T, -2 * R);
    }
}

}  // namespace detail

// dE/dT_i of the optimal cost E = sum_i T_i^(1-2r) a_i^T Q0 a_i (a: normalised coefficients)
// at fixed node derivatives 0 .. r-1 (the envelope theorem): with N = V^-1 diag(k) V the
// change of normalised coefficients under a change of T at fixed Hermite data,
// dE/dT = T^(-2r) [(1 - 2r) a^T Q0 a + 2 a^T Q0 N a], summed over the axes. r = 1 .. 8.
inline void duration_gradient(const double* durations, std::size_t M, const double* coef, int r,
                              int D, const double* N, double* out) {
    switch (r) {
        case 1: return detail::duration_gradient_fixed<1>(durations, M, coef, D, N, out);
        case 2: return detail::duration_gradient_fixed<2>(durations, M, coef, D, N, out);
        case 3: return detail::duration_gradient_fixed<3>(durations, M, coef, D, N, out);
        case 4: return detail::duration_gradient_fixed<4>(durations, M, coef, D, N, out);
        case 5: return detail::duration_gradient_fixed<5>(durations, M, coef, D, N, out);
        case 6: return detail::duration_gradient_fixed<6>(durations, M, coef, D, N, out);
        case 7: return detail::duration_gradient_fixed<7>(durations, M, coef, D, N, out);
        case 8: return detail::duration_gradient_fixed<8>(durations, M, coef, D, N, out);
        default: throw std::invalid_argument("duration_gradient: order must be 1 .. 8");
    }
}

}  // namespace quadtraj
