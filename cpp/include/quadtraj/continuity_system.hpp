// The minimum-derivative problem solved through its optimality conditions in the
// coefficients: the accurate formulation at any order and duration ratio.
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
// iterative refinement (residuals of the same rows, corrections with the same factors).
// Unlike the normal equations in the node derivatives, this keeps the accuracy of the
// problem itself when adjacent durations differ by orders of magnitude. Refinement with
// residuals in double suffices: one pass brings the error of the plain factorisation
// (up to 1e-8 at r = 8 and a ratio of 10) to the rounding level, as the tests against a
// 120-digit reference check (tests/test_planning_accuracy.py).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include "banded.hpp"
#include "min_derivative_data.hpp"

namespace quadtraj {

namespace detail {

// The constants of order R, made at compile time: fall[k][j] = j! / (j - k)! (zero for
// j < k), and q0[j][l], the cost integral of s^j s^l over [0, 1] after R derivatives.
template <int R>
struct OrderTables {
    static constexpr int K = 2 * R;
    double fall[K][K] = {};
    double q0[K][K] = {};
};

template <int R>
constexpr OrderTables<R> make_order_tables() {
    OrderTables<R> t;
    constexpr int K = 2 * R;
    for (int k = 0; k < K; ++k)
        for (int j = k; j < K; ++j) t.fall[k][j] = falling(j, k);
    for (int j = R; j < K; ++j)
        for (int l = R; l < K; ++l) t.q0[j][l] = t.fall[R][j] * t.fall[R][l] / (j + l - 2 * R + 1);
    return t;
}

template <int R>
inline constexpr OrderTables<R> order_tables = make_order_tables<R>();

// The rows of the optimality system of one problem, produced in order by next(); reset()
// starts again at the first row (the refinement passes read the rows again).
template <int R, int DD = 0>
class OptimalityRows {
    static constexpr int K = 2 * R, U = 2 * R - 1;

public:
    explicit OptimalityRows(const MinDerivativeInput& in)
        : in_(in), M_(in.nodes - 1), D_(DD > 0 ? DD : in.dim) {
        rhs_.assign(static_cast<std::size_t>(dim()), 0.0);
        // start rows, sorted by their column (keeps them inside the band)
        for (int k = 1; k < R; ++k) {  // (none for R = 1)
            const bool fix = fixed(0, k);
            start_[k - 1] = {fix ? k : K - 1 - k, fix ? k : 0};
        }
        std::sort(start_, start_ + (R - 1), [](const StartRow& a, const StartRow& b) { return a.deriv < b.deriv; });
        reset();
    }

    // the number of rows; every row has at most r entries left of the diagonal and r - 1
    // right of it (the widths of the banded solver)
    std::size_t size() const { return M_ * static_cast<std::size_t>(U); }

    void reset() {
        start_row_ = 0;
        piece_ = 0;
        slot_ = 0;
    }

    // Fill `view` with the next row (valid until the next call).
    void next(RowView& view) {
        view.values = vals_;
        view.rhs = rhs_.data();
        if constexpr (R == 1) {  // piecewise linear: only the waypoints
            waypoint_row(piece_++, view);
        } else {
            if (start_row_ < R - 1) {  // start condition: derivative `deriv` of piece 0 at s = 0
                const StartRow& row = start_[start_row_++];
                clear_rhs();
                view.first = static_cast<std::size_t>(row.deriv - 1);
                view.count = 1;
                vals_[0] = fall_[row.deriv][row.deriv];
                if (row.given) set_rhs_value(0, row.given, power(dur(0), row.given));
                return;
            }
            const std::size_t p = piece_;
            const int a = slot_;
            if (++slot_ == U) { slot_ = 0; ++piece_; }
            if (a == 0) {
                waypoint_row(p, view);
                return;
            }
            const std::size_t base = p * U;
            clear_rhs();
            if (p + 1 == M_) {  // end condition k = a at the last node
                const int k = a;
                const bool fix = fixed(M_, k);
                left_derivative(base, fix ? k : K - 1 - k, 1.0, view);
                if (fix) set_rhs_value(M_, k, power(dur(p), k));
                return;
            }
            // interior node p + 1, slot a = 1 .. 2r-2
            const std::size_t node = p + 1;
            const int k = a;
            if (k < R && fixed(node, k)) {  // derivative k of the left piece is given
                left_derivative(base, k, left_[k], view);
                set_rhs_value(node, k, h_[k]);
                return;
            }
            if (k >= R && fixed(node, K - 1 - k)) {  // ... and of the right piece
                const int kk = K - 1 - k;
                view.first = base + U + kk - 1;
                view.count = 1;
                vals_[0] = fall_[kk][kk] * right_[kk];
                set_rhs_value(node, kk, h_[kk]);
                return;
            }
            // continuity of derivative k
            left_derivative(base, k, left_[k], view);
            const int gap = k - 1;
            for (int g = 0; g < gap; ++g) vals_[view.count + g] = 0.0;
            vals_[view.count + gap] = -fall_[k][k] * right_[k];
            view.count += gap + 1;
        }
    }

    double dur(std::size_t p) const { return in_.times[p + 1] - in_.times[p]; }

private:
    struct StartRow {
        int deriv;  // the derivative this row constrains at s = 0
        int given;  // the fixed derivative order whose value is the rhs (0: natural condition)
    };

    static double power(double x, int k) {
        double out = 1.0;
        for (int i = 0; i < k; ++i) out *= x;
        return out;
    }

    bool fixed(std::size_t node, int k) const {
        if (in_.fixed) return in_.fixed[node * (R - 1) + (k - 1)] != 0;
        return node == 0 ? in_.start_rest : node + 1 == in_.nodes && in_.end_rest;
    }

    // the waypoint at the end of piece p: the sum of its normalised coefficients
    void waypoint_row(std::size_t p, RowView& view) {
        view.first = p * U;
        view.count = U;
        for (int j = 0; j < U; ++j) vals_[j] = 1.0;
        const int D = dim();
        const double* w0 = in_.waypoints + p * D;
        for (int d = 0; d < D; ++d) rhs_[d] = w0[D + d] - w0[d];
        if (p + 1 < M_) node_tables(p);
    }

    // the scale factors of the rows at interior node p + 1: (h / T_a)^k, (h / T_b)^k, h^k
    void node_tables(std::size_t p) {
        const double Ta = dur(p), Tb = dur(p + 1);
        const double h = std::min(Ta, Tb);
        const double ra = h / Ta, rb = h / Tb;
        left_[0] = right_[0] = h_[0] = 1.0;
        for (int k = 1; k < K - 1; ++k) {
            left_[k] = left_[k - 1] * ra;
            right_[k] = right_[k - 1] * rb;
            h_[k] = h_[k - 1] * h;
        }
    }

    void clear_rhs() {
        for (int d = 0; d < dim(); ++d) rhs_[d] = 0.0;  // a loop: memset costs more at D = 3
    }

    // derivative q of the piece starting at column `base`, at s = 1, times `scale`
    void left_derivative(std::size_t base, int q, double scale, RowView& view) {
        view.first = base + q - 1;
        view.count = U - q + 1;
        for (int j = q; j <= U; ++j) vals_[j - q] = fall_[q][j] * scale;
    }

    void set_rhs_value(std::size_t node, int k, double scale) {
        const int D = dim();
        if (!in_.fixed) {  // rest: zero
            for (int d = 0; d < D; ++d) rhs_[d] = 0.0;
            return;
        }
        const double* v = in_.values + (node * (R - 1) + (k - 1)) * D;
        for (int d = 0; d < D; ++d) rhs_[d] = v[d] * scale;
    }

    const MinDerivativeInput& in_;
    std::size_t M_;
    int dim() const { return DD > 0 ? DD : D_; }  // the axes, known at compile time when DD > 0

    const int D_;
    double vals_[U + 2] = {};
    std::vector<double> rhs_;  // (D,)
    static constexpr const double (&fall_)[K][K] = order_tables<R>.fall;
    double left_[K] = {}, right_[K] = {}, h_[K] = {};
    StartRow start_[R > 1 ? R - 1 : 1] = {};
    int start_row_ = 0;
    std::size_t piece_ = 0;
    int slot_ = 0;
};

// Largest |dx_j| relative to the largest |x| of its piece and axis (2r-1 unknowns a piece).
inline double relative_change(const double* dx, const double* x, std::size_t pieces, int u, int D) {
    double worst = 0.0;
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

// The residuals rhs - A x of every row, (n, D) row-major.
template <int R, int DD>
void residuals(OptimalityRows<R, DD>& rows, const double* x, int Drt, double* out) {
    const int D = DD > 0 ? DD : Drt;
    RowView view;
    rows.reset();
    for (std::size_t i = 0; i < rows.size(); ++i) {
        rows.next(view);
        double* res = out + i * D;
        for (int d = 0; d < D; ++d) res[d] = view.rhs[d];
        for (int c = 0; c < view.count; ++c) {
            const double a = view.values[c];
            const double* xc = x + (view.first + c) * D;
            for (int d = 0; d < D; ++d) res[d] -= a * xc[d];
        }
    }
}

// Solve the optimality system, then refine: residuals of the rows, corrections with the
// same factors, until the correction stops mattering (at most three passes). Returns the
// solution (M (2r-1), D), piece-major, inside the workspace; `change` receives the
// relative size of the last correction (an estimate of the remaining error).
template <int R, int DD>
const double* solve_rows_fixed(const MinDerivativeInput& in, int D, BandedWorkspace& ws, double& change) {
    OptimalityRows<R, DD> rows(in);
    const std::size_t n = rows.size();
    BandedSolver<R, R - 1, DD> solver(ws, n, D);
    solver.solve(rows);
    double* x = solver.solution();
    double* dx = ws.correction.grown(n * D);
    change = 0.0;
    for (int iteration = 0; iteration < 3; ++iteration) {
        residuals<R, DD>(rows, x, D, dx);
        solver.resolve(dx);
        change = relative_change(dx, x, in.nodes - 1, 2 * R - 1, D);
        for (std::size_t j = 0; j < n * D; ++j) x[j] += dx[j];
        if (!(change > 1e-13)) break;  // NaN ends too, and fails the caller's check
    }
    return x;
}

}  // namespace detail

namespace detail {

// Local-time coefficients, the cost and the node derivatives from the solution x
// (M (2r-1), D) in normalised time.
template <int R, int DD>
void write_outputs(const MinDerivativeInput& in, const double* x, MinDerivativeOutput& out) {
    constexpr int K = 2 * R, u = K - 1;
    constexpr const OrderTables<R>& tab = order_tables<R>;
    const int D = DD > 0 ? DD : in.dim;
    const std::size_t M = in.nodes - 1;
    for (int d = 0; d < D; ++d) out.cost[d] = 0.0;
    double a[K];  // one axis of one piece, normalised
    for (std::size_t p = 0; p < M; ++p) {
        const double T = in.times[p + 1] - in.times[p];
        const double inv = 1.0 / T;
        double w = inv;  // T^(1 - 2r)
        for (int i = 1; i < u; ++i) w *= inv;
        double* cp = out.coefficients + p * K * D;
        double* nd = out.node_derivatives + p * R * D;
        for (int d = 0; d < D; ++d) {
            a[0] = in.waypoints[p * D + d];
            for (int j = 1; j < K; ++j) a[j] = x[(p * u + j - 1) * D + d];
            double scale = 1.0;
            for (int j = 0; j < K; ++j) {
                cp[j * D + d] = a[j] * scale;
                scale *= inv;
            }
            out.cost[d] += w * upper_cost<R>(tab.q0, a);
            // derivatives 0 .. r-1 at the start of the piece
            scale = 1.0;
            for (int k = 0; k < R; ++k) {
                nd[k * D + d] = tab.fall[k][k] * a[k] * scale;
                scale *= inv;
            }
            if (p + 1 == M) {  // and at the end of the last piece
                scale = 1.0;
                for (int k = 0; k < R; ++k) {
                    double s = 0.0;
                    for (int j = k; j < K; ++j) s += tab.fall[k][j] * a[j];
                    nd[(R + k) * D + d] = s * scale;
                    scale *= inv;
                }
            }
        }
    }
}

// Solve by the continuity system; returns the estimated relative error (the size of the
// last refinement correction; NaN on a non-finite solve).
template <int R, int DD>
double solve_continuity(const MinDerivativeInput& in, MinDerivativeOutput& out, BandedWorkspace& ws) {
    double change = 0.0;
    const double* x = solve_rows_fixed<R, DD>(in, in.dim, ws, change);
    write_outputs<R, DD>(in, x, out);
    return change;
}

}  // namespace detail

}  // namespace quadtraj
