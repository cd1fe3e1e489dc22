// The minimum-derivative problem solved through its optimality conditions.
//
// Piece p of order r (degree 2r - 1, duration T_p) is written in normalised time
// s = tau / T_p as y_p(s) = sum_j a_pj s^j. The optimum is characterised by linear
// conditions on the a_pj: the waypoints at both ends of every piece; at each interior
// node continuity of the derivatives 1 .. 2r-2 (a fixed derivative k replaces the
// continuity of k by its value on both sides and drops the continuity of 2r-1-k); at an
// end node, each derivative k = 1 .. r-1 is either given or free, and a free one gives the
// natural condition y^(2r-1-k) = 0. a_p0 is the waypoint; the other 2r-1 unknowns of
// every piece are solved for.
//
// A continuity row of derivative k is scaled by h^k, h = min(T_a, T_b), the shorter of the
// two pieces meeting there: both sides are then O(1) multiples of normalised coefficients.
// With unknowns ordered by piece and the rows ordered as below every row has at most r
// entries left of the diagonal and r - 1 right of it, so the system is solved by a banded
// LU factorisation with partial pivoting in O(M r^2) time (banded.hpp), followed by
// iterative refinement with residuals in long double. Unlike the normal equations in the
// node derivatives, this keeps the accuracy of the problem itself when adjacent durations
// differ by orders of magnitude.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "banded.hpp"

namespace quadtraj {

// One problem's data; arrays are row-major and owned by the caller.
struct MinDerivativeInput {
    int order = 4;               // r
    std::size_t nodes = 0;       // n = M + 1
    int dim = 1;                 // D
    const double* times = nullptr;       // (n,)
    const double* waypoints = nullptr;   // (n, D)
    const std::uint8_t* fixed = nullptr; // (n, r-1): derivative k fixed at node i
    const double* values = nullptr;      // (n, r-1, D): values of the fixed derivatives
};

struct MinDerivativeOutput {
    double* coefficients = nullptr;      // (M, 2r, D), ascending powers of local time
    double* cost = nullptr;              // (D,)
    double* node_derivatives = nullptr;  // (n, r, D)
    double residual = 0.0;               // relative size of the last refinement correction
};

namespace detail {

inline double falling(int j, int k) {  // j! / (j - k)!
    double out = 1.0;
    for (int i = 0; i < k; ++i) out *= static_cast<double>(j - i);
    return out;
}

template <class S>
S ipow(S x, int k) {
    S out = 1;
    for (int i = 0; i < k; ++i) out *= x;
    return out;
}

// The rows of the optimality system of one problem, produced in order, with entries in
// the arithmetic S (double for the factorisation, long double for refinement residuals).
template <class S>
class OptimalityRows {
public:
    explicit OptimalityRows(const MinDerivativeInput& in)
        : in_(in), r_(in.order), u_(2 * in.order - 1), M_(in.nodes - 1), D_(in.dim) {
        vals_.assign(static_cast<std::size_t>(u_) + 2, S(0));
        rhs_.assign(static_cast<std::size_t>(D_), S(0));
        fall_.assign(static_cast<std::size_t>(2 * r_) * (2 * r_), S(0));
        for (int k = 0; k < 2 * r_; ++k)
            for (int j = k; j < 2 * r_; ++j) fall_[k * 2 * r_ + j] = S(falling(j, k));
        // start rows, sorted by their column (keeps them inside the band)
        for (int k = 1; k < r_; ++k) {
            const bool fix = fixed(0, k);
            start_.push_back({fix ? k : 2 * r_ - 1 - k, fix ? k : 0});
        }
        std::sort(start_.begin(), start_.end(), [](const auto& a, const auto& b) { return a.deriv < b.deriv; });
    }

    // the number of rows; every row has at most r entries left of the diagonal and r - 1
    // right of it (the widths solve_rows_fixed gives the banded solver)
    std::size_t size() const { return M_ * static_cast<std::size_t>(u_); }

    // Fill `view` with row i (valid until the next call).
    void operator()(std::size_t i, RowViewT<S>& view) {
        for (int d = 0; d < D_; ++d) rhs_[d] = S(0);  // a loop: memset costs more at D = 3
        view.values = vals_.data();
        view.rhs = rhs_.data();
        const std::size_t s0 = static_cast<std::size_t>(r_ - 1);
        if (i < s0) {  // start condition: derivative `deriv` of piece 0 at s = 0
            const StartRow& row = start_[i];
            const S T = dur(0);
            view.first = static_cast<std::size_t>(row.deriv - 1);
            view.count = 1;
            vals_[0] = fall_[row.deriv * 2 * r_ + row.deriv];
            if (row.given) set_rhs_value(0, row.given, ipow(T, row.given));
            return;
        }
        const std::size_t t = i - s0;
        const std::size_t p = t / u_;
        const int a = static_cast<int>(t % u_);
        const std::size_t base = p * u_;
        if (a == 0) {  // waypoint at the end of piece p
            view.first = base;
            view.count = u_;
            std::fill(vals_.begin(), vals_.begin() + u_, S(1));
            for (int d = 0; d < D_; ++d) rhs_[d] = S(wp(p + 1, d)) - S(wp(p, d));
            return;
        }
        if (p + 1 == M_) {  // end condition k = a at the last node
            const int k = a;
            const bool fix = fixed(M_, k);
            const int q = fix ? k : 2 * r_ - 1 - k;
            left_derivative(base, q, S(1), view);
            if (fix) set_rhs_value(M_, k, ipow(dur(p), k));
            return;
        }
        // interior node p + 1, slot a = 1 .. 2r-2
        const std::size_t node = p + 1;
        const S Ta = dur(p), Tb = dur(p + 1);
        const S h = std::min(Ta, Tb);
        const int k = a;
        if (k < r_ && fixed(node, k)) {  // derivative k of the left piece is given
            left_derivative(base, k, ipow(h / Ta, k), view);
            set_rhs_value(node, k, ipow(h, k));
            return;
        }
        if (k >= r_ && fixed(node, 2 * r_ - 1 - k)) {  // ... and of the right piece
            const int kk = 2 * r_ - 1 - k;
            view.first = base + u_ + kk - 1;
            view.count = 1;
            vals_[0] = fall_[kk * 2 * r_ + kk] * ipow(h / Tb, kk);
            set_rhs_value(node, kk, ipow(h, kk));
            return;
        }
        // continuity of derivative k
        left_derivative(base, k, ipow(h / Ta, k), view);
        const int gap = k - 1;
        for (int g = 0; g < gap; ++g) vals_[view.count + g] = S(0);
        vals_[view.count + gap] = -fall_[k * 2 * r_ + k] * ipow(h / Tb, k);
        view.count += gap + 1;
    }

    S dur(std::size_t p) const { return S(in_.times[p + 1]) - S(in_.times[p]); }
    double wp(std::size_t node, int d) const { return in_.waypoints[node * D_ + d]; }

private:
    struct StartRow {
        int deriv;  // the derivative this row constrains at s = 0
        int given;  // the fixed derivative order whose value is the rhs (0: natural condition)
    };

    bool fixed(std::size_t node, int k) const { return in_.fixed[node * (r_ - 1) + (k - 1)] != 0; }

    // derivative q of the piece starting at column `base`, at s = 1, times `scale`
    void left_derivative(std::size_t base, int q, S scale, RowViewT<S>& view) {
        view.first = base + q - 1;
        view.count = u_ - q + 1;
        for (int j = q; j <= u_; ++j) vals_[j - q] = fall_[q * 2 * r_ + j] * scale;
    }

    void set_rhs_value(std::size_t node, int k, S scale) {
        const double* v = in_.values + (node * (r_ - 1) + (k - 1)) * D_;
        for (int d = 0; d < D_; ++d) rhs_[d] = S(v[d]) * scale;
    }

    const MinDerivativeInput& in_;
    int r_, u_;
    std::size_t M_;
    int D_;
    std::vector<S> vals_, rhs_, fall_;
    std::vector<StartRow> start_;
};

}  // namespace detail

namespace detail {

// The solution (M (2r-1), D) of the optimality system, piece-major.
// Largest |dx_j| relative to the largest |x| of its piece (2r-1 unknowns a piece).
inline double relative_change(const std::vector<double>& dx, const std::vector<double>& x, int u, int D) {
    double worst = 0.0;
    const std::size_t pieces = x.size() / (static_cast<std::size_t>(u) * D);
    for (std::size_t p = 0; p < pieces; ++p)
        for (int d = 0; d < D; ++d) {
            double big = 0.0, step = 0.0;
            for (int j = 0; j < u; ++j) {
                const std::size_t at = (p * u + j) * D + d;
                big = std::max(big, std::fabs(x[at]));
                step = std::max(step, std::fabs(dx[at]));
            }
            const double e = step / (big + std::numeric_limits<double>::min());
            if (!(e <= worst)) worst = e;
        }
    return worst;
}

// Solve the optimality system, then refine: residuals in long double, corrections with the
// same factors. `change` receives the relative size of the last correction (an estimate of
// the remaining error).
template <int R, int DD>
std::vector<double> solve_rows_fixed(const MinDerivativeInput& in, int D, double& change) {
    OptimalityRows<double> rows(in);
    BandedSolver<R, R - 1, DD> solver(rows.size(), D);
    solver.solve(rows);
    std::vector<double>& x = solver.solution();
    OptimalityRows<long double> exact(in);
    RowViewT<long double> view;
    std::vector<double> dx(x.size());
    std::vector<long double> res(static_cast<std::size_t>(D));
    change = 0.0;
    for (int iteration = 0; iteration < 3; ++iteration) {
        for (std::size_t i = 0; i < rows.size(); ++i) {
            exact(i, view);
            for (int d = 0; d < D; ++d) res[d] = view.rhs[d];
            for (int c = 0; c < view.count; ++c) {
                const long double a = view.values[c];
                const double* xc = &x[(view.first + c) * D];
                for (int d = 0; d < D; ++d) res[d] -= a * xc[d];
            }
            for (int d = 0; d < D; ++d) dx[i * D + d] = static_cast<double>(res[d]);
        }
        solver.resolve(dx.data());
        change = relative_change(dx, x, 2 * R - 1, D);
        for (std::size_t j = 0; j < x.size(); ++j) x[j] += dx[j];
        if (!(change > 1e-13)) break;  // NaN ends too, and fails the caller's check
    }
    return std::move(x);
}

template <int R>
std::vector<double> solve_rows(const MinDerivativeInput& in, int D, double& change) {
    switch (D) {  // the usual axis counts get unrolled loops
        case 1: return solve_rows_fixed<R, 1>(in, D, change);
        case 3: return solve_rows_fixed<R, 3>(in, D, change);
        case 4: return solve_rows_fixed<R, 4>(in, D, change);
        default: return solve_rows_fixed<R, 0>(in, D, change);
    }
}

inline std::vector<double> solve_rows(const MinDerivativeInput& in, int r, int D, double& change) {
    switch (r) {
        case 1: return solve_rows<1>(in, D, change);
        case 2: return solve_rows<2>(in, D, change);
        case 3: return solve_rows<3>(in, D, change);
        case 4: return solve_rows<4>(in, D, change);
        case 5: return solve_rows<5>(in, D, change);
        case 6: return solve_rows<6>(in, D, change);
        case 7: return solve_rows<7>(in, D, change);
        case 8: return solve_rows<8>(in, D, change);
        default: throw std::invalid_argument("order must be 1 .. 8");
    }
}

}  // namespace detail

// Solve one problem; throws SingularSystem when the factorisation meets a zero pivot.
inline void solve_min_derivative(const MinDerivativeInput& in, MinDerivativeOutput& out) {
    const int r = in.order, D = in.dim, K = 2 * r;
    const std::size_t M = in.nodes - 1;
    std::vector<double> a(M * K * D);  // normalised coefficients (M, 2r, D)
    double change = 0.0;
    const std::vector<double> solution = detail::solve_rows(in, r, D, change);
    const double* x = solution.data();  // (M (2r-1), D), piece-major
    for (std::size_t p = 0; p < M; ++p) {
        for (int d = 0; d < D; ++d) a[(p * K) * D + d] = in.waypoints[p * D + d];
        std::copy(x + p * (K - 1) * D, x + (p + 1) * (K - 1) * D, &a[(p * K + 1) * D]);
    }

    // the size of the last refinement correction estimates the error left (NaN stays NaN)
    out.residual = change;

    // local-time coefficients, cost and node derivatives
    std::vector<double> q0(static_cast<std::size_t>(K) * K, 0.0);
    for (int j = r; j < K; ++j)
        for (int l = r; l < K; ++l)
            q0[j * K + l] = detail::falling(j, r) * detail::falling(l, r) / (j + l - 2 * r + 1);
    for (int d = 0; d < D; ++d) out.cost[d] = 0.0;
    for (std::size_t p = 0; p < M; ++p) {
        const double T = in.times[p + 1] - in.times[p];
        const double inv = 1.0 / T;
        const double* ap = &a[p * K * D];
        double scale = 1.0;
        for (int j = 0; j < K; ++j) {
            for (int d = 0; d < D; ++d) out.coefficients[(p * K + j) * D + d] = ap[j * D + d] * scale;
            scale *= inv;
        }
        const double w = std::pow(T, 1 - 2 * r);
        for (int d = 0; d < D; ++d) {
            double c = 0.0;
            for (int j = r; j < K; ++j) {
                double row = 0.0;
                for (int l = r; l < K; ++l) row += q0[j * K + l] * ap[l * D + d];
                c += ap[j * D + d] * row;
            }
            out.cost[d] += w * c;
        }
        // derivatives 0 .. r-1 at the start of the piece
        double fact = 1.0;
        scale = 1.0;
        for (int k = 0; k < r; ++k) {
            if (k > 0) fact *= k;
            for (int d = 0; d < D; ++d)
                out.node_derivatives[(p * r + k) * D + d] = fact * ap[k * D + d] * scale;
            scale *= inv;
        }
        if (p + 1 == M) {  // and at the end of the last piece
            scale = 1.0;
            for (int k = 0; k < r; ++k) {
                for (int d = 0; d < D; ++d) {
                    double s = 0.0;
                    for (int j = k; j < K; ++j) s += detail::falling(j, k) * ap[j * D + d];
                    out.node_derivatives[((p + 1) * r + k) * D + d] = s * scale;
                }
                scale *= inv;
            }
        }
    }
}

}  // namespace quadtraj
