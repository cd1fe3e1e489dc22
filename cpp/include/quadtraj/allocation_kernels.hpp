// The small kernels of time allocation (allocation.hpp): the duration-ratio test, the
// common factor that meets a total, the KKT residual of the box-and-total problem and a
// Cholesky factorisation of a symmetric band matrix.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace quadtraj {

// The total-duration constraint: none, sum T = S, or sum T <= S.
enum class TotalKind { none = 0, equal = 1, upper = 2 };

namespace alloc {

// The largest of x[i+1]/x[i] and x[i]/x[i+1] is at most limit (with a 1e-12 margin).
inline bool within_ratio(const double* t, std::size_t M, double limit) {
    for (std::size_t i = 1; i < M; ++i) {
        const double q = t[i] > t[i - 1] ? t[i] / t[i - 1] : t[i - 1] / t[i];
        if (!(q <= limit * (1.0 - 1e-12))) return false;
    }
    return true;
}

// clip(a x_i, lo_i, hi_i) over the indices with use[i] (all when use == nullptr), with the
// common factor a making their sum `target`; the others are left. Bisection on log a
// brackets the set of clipped entries; the factor is then solved exactly on that set.
inline void fit_total(double* x, const double* lo, const double* hi, std::size_t M, double target,
                      const std::uint8_t* use = nullptr) {
    auto on = [&](std::size_t i) { return use == nullptr || use[i]; };
    auto excess = [&](double log_a) {
        const double a = std::exp(log_a);
        double s = 0.0;
        for (std::size_t i = 0; i < M; ++i)
            if (on(i)) s += std::clamp(a * x[i], lo[i], hi[i]);
        return s - target;
    };
    double a_lo = std::numeric_limits<double>::infinity(), a_hi = -a_lo;
    for (std::size_t i = 0; i < M; ++i)
        if (on(i)) {
            a_lo = std::min(a_lo, std::log(lo[i] / x[i]));
            a_hi = std::max(a_hi, std::log(hi[i] / x[i]));
        }
    if (!(a_lo <= a_hi)) return;  // nothing to fit
    a_lo -= 1.0;
    a_hi += 1.0;
    if (excess(a_lo) >= 0.0) {
        for (std::size_t i = 0; i < M; ++i)
            if (on(i)) x[i] = lo[i];
        return;
    }
    if (excess(a_hi) <= 0.0) {
        for (std::size_t i = 0; i < M; ++i)
            if (on(i)) x[i] = hi[i];
        return;
    }
    for (int k = 0; k < 200 && a_hi - a_lo > 1e-15 * std::max(1.0, std::abs(a_lo)); ++k) {
        const double mid = 0.5 * (a_lo + a_hi);
        (excess(mid) < 0.0 ? a_lo : a_hi) = mid;
    }
    // on the bracket's clipped set the sum is linear in a: solve it exactly
    const double a_mid = std::exp(0.5 * (a_lo + a_hi));
    double fixed = 0.0, moving = 0.0;
    for (std::size_t i = 0; i < M; ++i) {
        if (!on(i)) continue;
        const double v = a_mid * x[i];
        if (v <= lo[i]) fixed += lo[i];
        else if (v >= hi[i]) fixed += hi[i];
        else moving += x[i];
    }
    const double a = moving > 0.0 ? (target - fixed) / moving : a_mid;
    const double use_a = (std::isfinite(a) && a > 0.0) ? a : a_mid;
    for (std::size_t i = 0; i < M; ++i)
        if (on(i)) x[i] = std::clamp(use_a * x[i], lo[i], hi[i]);
}

// The KKT residual and multiplier (see the header; as allocation_solver.kkt_residual):
// g = dE/dT + w, the bounds active within a relative 1e-9.
inline double kkt_residual(const double* g, double weight, const double* t, const double* lo, const double* hi,
                           std::size_t M, TotalKind kind, double total, double* nu_out = nullptr) {
    const double inf = std::numeric_limits<double>::infinity();
    double a = -inf, b = -inf, scale = 0.0, sum = 0.0;
    for (std::size_t i = 0; i < M; ++i) {
        const bool at_lo = t[i] <= lo[i] * (1.0 + 1e-9), at_hi = t[i] >= hi[i] * (1.0 - 1e-9);
        if (!at_hi) a = std::max(a, -g[i]);
        if (!at_lo) b = std::max(b, g[i]);
        scale = std::max(scale, std::abs(g[i] - weight));
        sum += t[i];
    }
    scale += weight;
    if (!(scale > 0.0)) scale = 1.0;
    const bool active = kind == TotalKind::equal || (kind == TotalKind::upper && sum >= total * (1.0 - 1e-9));
    double nu = 0.0;
    if (active && std::isfinite(a) && std::isfinite(b)) nu = 0.5 * (a - b);
    else if (active) nu = std::isfinite(a) ? a : (std::isfinite(b) ? -b : 0.0);
    if (kind == TotalKind::upper) nu = std::max(nu, 0.0);
    if (nu_out) *nu_out = nu;
    return std::max({0.0, a - nu, b + nu}) / scale;
}

// Cholesky factorisation in place of a symmetric band matrix, lower band stored as
// L[i * (b + 1) + k] = A(i, i - k), k = 0 .. b (dense: b = n - 1). False if not positive
// definite.
inline bool band_cholesky(double* L, std::size_t n, std::size_t b) {
    const std::size_t w = b + 1;
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t k0 = i > b ? i - b : 0;
        for (std::size_t j = k0; j <= i; ++j) {  // L(i, j)
            double s = L[i * w + (i - j)];
            const std::size_t m0 = std::max(k0, j > b ? j - b : 0);
            for (std::size_t m = m0; m < j; ++m) s -= L[i * w + (i - m)] * L[j * w + (j - m)];
            if (j == i) {
                if (!(s > 0.0) || !std::isfinite(s)) return false;
                L[i * w] = std::sqrt(s);
            } else {
                L[i * w + (i - j)] = s / L[j * w];
            }
        }
    }
    return true;
}

// Solve L L^T x = r in place.
inline void band_solve(const double* L, std::size_t n, std::size_t b, double* x) {
    const std::size_t w = b + 1;
    for (std::size_t i = 0; i < n; ++i) {
        double s = x[i];
        for (std::size_t m = i > b ? i - b : 0; m < i; ++m) s -= L[i * w + (i - m)] * x[m];
        x[i] = s / L[i * w];
    }
    for (std::size_t i = n; i-- > 0;) {
        double s = x[i];
        for (std::size_t m = i + 1; m < n && m <= i + b; ++m) s -= L[m * w + (m - i)] * x[m];
        x[i] = s / L[i * w];
    }
}

}  // namespace alloc

}  // namespace quadtraj
