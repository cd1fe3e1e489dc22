// The minimum-derivative problem solved in its node derivatives.
//
// Piece p of order r (degree 2r - 1, duration T_p) is fixed by its Hermite data: the
// derivatives 0 .. r-1 at both of its ends. In normalised time s = tau / T the data are
// h = [T^k y^(k)(0), T^k y^(k)(T)], the normalised coefficients are c = V^-1 h, and the
// cost of the piece is T^(1 - 2r) h^T G h with G = V^-T Q0 V^-1 (V the Hermite matrix,
// Q0 the cost of normalised coefficients; both depend on r alone). The positions are the
// waypoints; the optimum over the free derivatives 1 .. r-1 at the nodes solves a
// symmetric positive definite block-tridiagonal system, one (r-1) x (r-1) block per node,
// the same matrix for every axis.
//
// Scaling. With s_i = min(T_{i-1}, T_i), the shorter of the pieces at node i, the unknowns
// are x_ik = y^(k)_i / s_i^(r-1-k). Then piece p contributes
// G_kl (s_a / T)^(r-1-k) (s_b / T)^(r-1-l) / T to the system: every entry of node i's
// rows is at most the size of G / s_i, the shorter piece contributing G / s_i itself.
// (A factor sqrt(s_i) more in the unknowns would make every entry at most G; LDL^T is
// unchanged by such a diagonal scaling up to rounding, so the integer powers keep the
// range without a square root per piece and node.) The system is factored by block
// LDL^T without pivoting in O(M r^3) time (no square roots: the pivots' divisions alone
// lie on the chain from node to node). Its condition
// is still that of the Hermite parametrisation: G restricted to the derivatives of one
// piece is singular (the polynomials of degree < r that vanish at both ends cost
// nothing), so those directions are held only by the neighbours, and the condition grows
// with the order and with the ratio of adjacent durations (min_derivative.hpp says where
// this formulation is used). The result's optimality residual is measured from its
// coefficients (write()).
//
// A fixed derivative becomes an identity row of the system, its value moved to the right
// side; a free end derivative is an unknown like an interior one, which gives the natural
// boundary conditions. Right sides are formed from waypoint differences, so large common
// offsets cost no accuracy.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include "buffer.hpp"
#include "lanes.hpp"
#include "min_derivative_data.hpp"

namespace quadtraj {

namespace detail {

// The constants of order R, made at compile time in long double and rounded once.
template <int R>
struct HermiteTables {
    static constexpr int K = 2 * R;
    double gram[K][K] = {};       // G: cost of normalised Hermite data
    double upper[R][K] = {};      // rows R .. 2R-1 of V^-1
    double q0[K][K] = {};         // cost of normalised coefficients (j, l >= R)
    double inv_factorial[R] = {};  // 1 / k!
    double fall[K][K] = {};       // j! / (j - k)! (zero for j < k)
};

constexpr long double magnitude(long double v) { return v < 0 ? -v : v; }

template <int R>
constexpr HermiteTables<R> make_hermite_tables() {
    constexpr int K = 2 * R;
    HermiteTables<R> t;
    long double a[K][2 * K] = {};  // [V | I], reduced to [I | V^-1]
    long double factorial = 1.0L;
    for (int k = 0; k < R; ++k) {
        if (k > 0) factorial *= k;
        a[k][k] = factorial;  // derivative k at s = 0
        for (int j = k; j < K; ++j) a[R + k][j] = falling(j, k);  // ... and at s = 1
        t.inv_factorial[k] = static_cast<double>(1.0L / factorial);
    }
    for (int k = 0; k < K; ++k)
        for (int j = k; j < K; ++j) t.fall[k][j] = falling(j, k);
    for (int i = 0; i < K; ++i) a[i][K + i] = 1.0L;
    for (int c = 0; c < K; ++c) {
        int p = c;
        for (int r = c + 1; r < K; ++r)
            if (magnitude(a[r][c]) > magnitude(a[p][c])) p = r;
        for (int j = 0; j < 2 * K; ++j) {
            const long double s = a[c][j];
            a[c][j] = a[p][j];
            a[p][j] = s;
        }
        const long double inv = 1.0L / a[c][c];
        for (int j = 0; j < 2 * K; ++j) a[c][j] *= inv;
        for (int r = 0; r < K; ++r) {
            const long double f = a[r][c];
            if (r == c || f == 0.0L) continue;
            for (int j = 0; j < 2 * K; ++j) a[r][j] -= f * a[c][j];
        }
    }
    long double q0[K][K] = {};
    for (int j = R; j < K; ++j)
        for (int l = R; l < K; ++l) {
            q0[j][l] = static_cast<long double>(falling(j, R)) * falling(l, R) / (j + l - 2 * R + 1);
            t.q0[j][l] = static_cast<double>(q0[j][l]);
        }
    for (int i = 0; i < R; ++i)
        for (int j = 0; j < K; ++j) t.upper[i][j] = static_cast<double>(a[R + i][K + j]);
    long double qv[K][K] = {};  // Q0 V^-1
    for (int j = R; j < K; ++j)
        for (int c = 0; c < K; ++c)
            for (int l = R; l < K; ++l) qv[j][c] += q0[j][l] * a[l][K + c];
    for (int r = 0; r < K; ++r)
        for (int c = 0; c < K; ++c) {
            long double g = 0.0L;
            for (int j = R; j < K; ++j) g += a[j][K + r] * qv[j][c];
            t.gram[r][c] = static_cast<double>(g);
        }
    return t;
}

template <int R>
inline constexpr HermiteTables<R> hermite_tables = make_hermite_tables<R>();

// The system of one problem of order R >= 2 with DD axes (0: given at run time); with
// WideLanes, its per-axis arithmetic takes three or four axes at a time (lanes.hpp).
template <int R, int DD, bool WideLanes = false>
class NodeSystem {
    static constexpr int m = R - 1, K = 2 * R, mm = m * m;
    static constexpr const HermiteTables<R>& tab = hermite_tables<R>;

public:
    // The system of one problem. With `factored`, the matrix is not factored again: its
    // factor is read from `factored` (made by factor_matrix() of a system on the same times and
    // fixed mask, which several threads may then share read-only); `ws` holds the rest.
    NodeSystem(const MinDerivativeInput& in, NodeWorkspace& ws, const NodeWorkspace* factored = nullptr)
        : in_(in), n_(in.nodes), M_(in.nodes - 1), D_(DD > 0 ? DD : in.dim), factored_(factored != nullptr) {
        const std::size_t unknowns = n_ * m * static_cast<std::size_t>(stride());
        if (factored) {
            L_ = factored->factor.data();
            W_ = factored->coupling.data();
            pieces_ = factored->pieces.data();
            units_ = factored->units.data();
        } else {
            L_ = ws.factor.grown(n_ * mm);
            W_ = ws.coupling.grown(M_ * mm);
        }
        x_ = ws.x.grown(unknowns);
        nonzero_ = ws.nonzero.grown(n_);
        dx_ = ws.dx.grown(unknowns);
        r_ = ws.scratch.grown(2 * m * static_cast<std::size_t>(stride()));
    }

    // Factor the matrix alone (no right side) into ws, with the scales of every piece and
    // node, for systems made with `factored` = ws.
    void factor_matrix(NodeWorkspace& ws) {
        double A[mm], Aa[mm], Ab[mm], B[mm];
        for (int j = 0; j < mm; ++j) A[j] = 0.0;
        double* stored = ws.pieces.grown(M_ * kPieceValues);
        double* units = ws.units.grown(n_ * m);
        for (std::size_t i = 0; i < n_; ++i) node_units(i, units + i * m);
        for (std::size_t p = 0; p < M_; ++p) {
            const Piece f = piece(p);
            store_piece(f, stored + p * kPieceValues);
            blocks(f, Aa, Ab, B);
            factor_piece(p, A, Aa, Ab, B);
        }
        mask(A, M_, M_);
        factor(M_, A, L_ + M_ * mm);
    }

    // Solve; x starts at the fixed values (zero elsewhere). Where every fixed value is zero
    // (rest ends), the solution is the step itself (the fixed rows' steps are zero).
    void solve() {
        const int D = dim(), S = stride();
        bool any = false;
        for (std::size_t i = 0; i < n_; ++i) {
            nonzero_[i] = 0;
            if (!fixed_any(i)) continue;
            double* x = x_ + i * m * S;
            double u[m];
            units_at(i, u);
            for (int k = 0; k < m; ++k)
                for (int d = 0; d < S; ++d) {
                    x[k * S + d] = d < D && fixed(i, k + 1) ? value(i, k + 1, d) / u[k] : 0.0;
                    if (x[k * S + d] != 0.0) nonzero_[i] = 1;
                }
            any = any || nonzero_[i];
        }
        if (!any) {
            sweep();
            x_ = dx_;
            return;
        }
        for (std::size_t i = 0; i < n_; ++i)
            if (!fixed_any(i))
                for (int j = 0; j < m * S; ++j) x_[i * m * S + j] = 0.0;
        sweep();
        for (std::size_t j = 0; j < n_ * m * S; ++j) x_[j] += dx_[j];
    }

    double write(MinDerivativeOutput& out) const;

private:
    struct Piece {
        double invT;           // 1 / T, T the duration
        double wT, unscale;    // T^(1 - r) and T^(r - 1)
        double ea[m], eb[m];   // (s / T)^(r - 1 - k) at both ends, k = 1 .. m
    };
    static constexpr int kPieceValues = 3 + 2 * m;
    static void store_piece(const Piece& f, double* to) {
        to[0] = f.invT;
        to[1] = f.wT;
        to[2] = f.unscale;
        for (int k = 0; k < m; ++k) {
            to[3 + k] = f.ea[k];
            to[3 + m + k] = f.eb[k];
        }
    }
    // piece p's scales: stored with a shared factor, else computed
    Piece piece_at(std::size_t p) const {
        if (!pieces_) return piece(p);
        const double* from = pieces_ + p * kPieceValues;
        Piece f;
        f.invT = from[0];
        f.wT = from[1];
        f.unscale = from[2];
        for (int k = 0; k < m; ++k) {
            f.ea[k] = from[3 + k];
            f.eb[k] = from[3 + m + k];
        }
        return f;
    }
    void units_at(std::size_t i, double* u) const {
        if (!units_) return node_units(i, u);
        for (int k = 0; k < m; ++k) u[k] = units_[i * m + k];
    }

    int dim() const { return DD > 0 ? DD : D_; }
    // the row length of this system's own buffers (x, dx, r): wide lanes pad three axes to four
    int stride() const { return WideLanes && dim() == 3 ? 4 : dim(); }
    double dur(std::size_t p) const { return in_.times[p + 1] - in_.times[p]; }
    double node_scale(std::size_t i) const {
        if (i == 0) return dur(0);
        if (i == M_) return dur(M_ - 1);
        return std::min(dur(i - 1), dur(i));
    }
    bool fixed(std::size_t i, int k) const {
        if (in_.fixed) return in_.fixed[i * m + (k - 1)] != 0;
        if (i == 0) return in_.start_rest;
        return i == M_ && in_.end_rest;
    }
    double value(std::size_t i, int k, int d) const {
        return in_.fixed ? in_.values[(i * m + (k - 1)) * dim() + d] : 0.0;
    }
    // y^(k) = x_k u[k - 1] at node i
    void node_units(std::size_t i, double* u) const {
        const double s = node_scale(i);
        double f = 1.0;
        for (int k = m; k >= 1; --k) {
            u[k - 1] = f;
            f *= s;
        }
    }
    Piece piece(std::size_t p) const {
        Piece f;
        const double T = dur(p);
        f.invT = 1.0 / T;
        f.wT = 1.0;
        f.unscale = 1.0;
        for (int k = 1; k < R; ++k) {
            f.wT *= f.invT;
            f.unscale *= T;
        }
        const double ra = node_scale(p) * f.invT, rb = node_scale(p + 1) * f.invT;
        double ga = 1.0, gb = 1.0;
        for (int k = m; k >= 1; --k) {
            f.ea[k - 1] = ga;
            f.eb[k - 1] = gb;
            ga *= ra;
            gb *= rb;
        }
        return f;
    }

    // The blocks of piece p: node a with itself and node b with itself (symmetric: their
    // lower triangles alone are made and read), a with b.
    void blocks(const Piece& f, double* Aa, double* Ab, double* B) const {
        for (int k = 0; k < m; ++k) {
            const double ak = f.ea[k] * f.invT, bk = f.eb[k] * f.invT;
            for (int l = 0; l <= k; ++l) {
                Aa[k * m + l] = ak * f.ea[l] * tab.gram[k + 1][l + 1];
                Ab[k * m + l] = bk * f.eb[l] * tab.gram[R + k + 1][R + l + 1];
            }
            for (int l = 0; l < m; ++l) B[k * m + l] = ak * f.eb[l] * tab.gram[k + 1][R + l + 1];
        }
    }
    static double lower(const double* S, int k, int l) { return k >= l ? S[k * m + l] : S[l * m + k]; }
    // whether the start point x is zero at nodes p and p + 1 (then the blocks do not
    // enter the right side)
    bool start_zero(std::size_t p) const { return !nonzero_[p] && !nonzero_[p + 1]; }

    // ra (m, D) += the residual rows of node a from piece p, rb (m, D) = those of node b,
    // at the start point x (the fixed values, zero elsewhere); the blocks only when x is
    // not zero there
    void piece_residual(std::size_t p, const Piece& f, const double* Aa, const double* Ab, const double* B,
                        double* ra, double* rb) const {
        const int D = dim(), S = stride();
        const double* xa = x_ + p * m * S;
        const double* xb = xa + m * S;
        const double* w = in_.waypoints + p * D;
        double ga[m], gb[m];
        const double wp = f.wT * f.invT;  // T^-r: the positions' weight
        for (int k = 0; k < m; ++k) {
            ga[k] = f.ea[k] * wp * tab.gram[k + 1][0];
            gb[k] = f.eb[k] * wp * tab.gram[R + k + 1][0];
        }
        for_lanes<WideLanes>(D, [&](auto v, int d) {
            const auto delta = load(w + d, v) - load(w + D + d, v);
            for (int k = 0; k < m; ++k) {
                auto oa = load_padded(ra + k * S + d, v) - ga[k] * delta;
                auto ob = -gb[k] * delta;
                if (Aa)
                    for (int l = 0; l < m; ++l) {
                        const auto xl = load_padded(xa + l * S + d, v), yl = load_padded(xb + l * S + d, v);
                        oa -= lower(Aa, k, l) * xl + B[k * m + l] * yl;
                        ob -= B[l * m + k] * xl + lower(Ab, k, l) * yl;
                    }
                store_padded(ra + k * S + d, oa);
                store_padded(rb + k * S + d, ob);
            }
        });
        if (!fixed_any(p)) return;
        for (int k = 0; k < m; ++k)
            if (fixed(p, k + 1))
                for (int d = 0; d < S; ++d) ra[k * S + d] = 0.0;
    }
    bool fixed_any(std::size_t i) const {
        if (!in_.fixed) return (i == 0 && in_.start_rest) || (i == M_ && in_.end_rest);
        for (int k = 1; k < R; ++k)
            if (fixed(i, k)) return true;
        return false;
    }
    // zero the rows and columns of node i's fixed derivatives in a block: rows of node
    // `row`, columns of node `col` (nothing unless Masked: no fixed derivative there)
    template <bool Masked = true>
    void mask(double* A, std::size_t row, std::size_t col) const {
        if constexpr (!Masked) return;
        if (fixed_any(row))
            for (int k = 0; k < m; ++k)
                if (fixed(row, k + 1))
                    for (int l = 0; l < m; ++l) A[k * m + l] = 0.0;
        if (fixed_any(col))
            for (int l = 0; l < m; ++l)
                if (fixed(col, l + 1))
                    for (int k = 0; k < m; ++k) A[k * m + l] = 0.0;
    }

    // LDL^T factor of A (m x m, its lower triangle; the fixed rows' diagonals set to one)
    // into L: the unit lower factor below the diagonal, the reciprocals of the pivots D on
    // it. The factor is made in registers and stored once (a store read back at once stalls).
    template <bool Masked = true>
    void factor(std::size_t i, double* A, double* L) const {
        if constexpr (Masked)
            if (fixed_any(i))
                for (int k = 0; k < m; ++k)
                    if (fixed(i, k + 1)) A[k * m + k] = 1.0;
        double pivot[m], l[mm];
        for (int j = 0; j < m; ++j) {
            double d = A[j * m + j];
            for (int q = 0; q < j; ++q) d -= l[j * m + q] * l[j * m + q] * pivot[q];
            if (!(d > 0.0) || !std::isfinite(d)) throw SingularSystem("non-positive or non-finite pivot");
            const double inv = 1.0 / d;
            pivot[j] = d;
            l[j * m + j] = inv;
            for (int i2 = j + 1; i2 < m; ++i2) {
                double v = A[i2 * m + j];
                for (int q = 0; q < j; ++q) v -= l[i2 * m + q] * l[j * m + q] * pivot[q];
                l[i2 * m + j] = v * inv;
            }
        }
        for (int j = 0; j < m; ++j)
            for (int q = 0; q <= j; ++q) L[j * m + q] = l[j * m + q];
    }
    // y (m, m) <- L^-1 y, L the unit lower factor
    static void forward(const double* L, double* y) {
        for (int j = 1; j < m; ++j) {
            double* yj = y + j * m;
            for (int q = 0; q < j; ++q) {
                const double l = L[j * m + q];
                const double* yq = y + q * m;
                for (int c = 0; c < m; ++c) yj[c] -= l * yq[c];
            }
        }
    }
    // y (m lanes of one or two axes) <- L^-1 y, L the unit lower factor
    template <class V>
    static void forward_lanes(const double* L, V* y) {
        for (int j = 1; j < m; ++j)
            for (int q = 0; q < j; ++q) y[j] -= L[j * m + q] * y[q];
    }
    // y <- D^-1 y
    template <class V>
    static void pivots_lanes(const double* L, V* y) {
        for (int j = 0; j < m; ++j) y[j] *= L[j * m + j];
    }
    // y <- L^-T y
    template <class V>
    static void backward_lanes(const double* L, V* y) {
        for (int j = m - 1; j-- > 0;)
            for (int q = j + 1; q < m; ++q) y[j] -= L[q * m + j] * y[q];
    }

    // The matrix step of piece p: with A the Schur complement of node p so far (its own
    // blocks added here), the factor L_p D_p L_p^T and the coupling W_p = D_p^-1 L_p^-1 B;
    // A becomes node p + 1's part from this piece, Ab - B^T A^-1 B = Ab - (L_p^-1 B)^T W_p.
    template <bool Masked = true>
    void factor_piece(std::size_t p, double* A, const double* Aa, double* Ab, double* B) const {
        double* L = L_ + p * mm;
        double* W = W_ + p * mm;
        for (int k = 0; k < m; ++k)
            for (int l = 0; l <= k; ++l) A[k * m + l] += Aa[k * m + l];
        mask<Masked>(A, p, p);
        factor<Masked>(p, A, L);
        mask<Masked>(B, p, p + 1);
        forward(L, B);  // L^-1 B
        for (int q = 0; q < m; ++q)
            for (int c = 0; c < m; ++c) W[q * m + c] = B[q * m + c] * L[q * m + q];
        mask<Masked>(Ab, p + 1, p + 1);
        for (int k = 0; k < m; ++k)
            for (int l = 0; l <= k; ++l) {  // symmetric: the lower triangle
                double v = Ab[k * m + l];
                for (int q = 0; q < m; ++q) v -= B[q * m + k] * W[q * m + l];
                A[k * m + l] = v;
            }
    }
    // The right-side step of piece p once node p's rows are complete in rcur: z = L_p^-1
    // rcur, node p + 1's rows get -W_p^T z (= -B^T A_p^-1 rcur), and dx_p keeps D_p^-1 z.
    template <bool Masked = true>
    void forward_piece(std::size_t p, const double* rcur, double* rnext) const {
        const int D = dim(), S = stride();
        const double* L = L_ + p * mm;
        const double* W = W_ + p * mm;
        double* y = dx_ + p * m * S;
        for_lanes<WideLanes>(D, [&](auto v, int d) {
            decltype(v) yl[m] = {};
            for (int j = 0; j < m; ++j) yl[j] = load_padded(rcur + j * S + d, v);
            forward_lanes(L, yl);
            for (int k = 0; k < m; ++k) {
                auto next = load_padded(rnext + k * S + d, v);
                for (int q = 0; q < m; ++q) next -= W[q * m + k] * yl[q];
                store_padded(rnext + k * S + d, next);
            }
            pivots_lanes(L, yl);
            for (int j = 0; j < m; ++j) store_padded(y + j * S + d, yl[j]);
        });
        if (Masked && fixed_any(p + 1))
            for (int k = 0; k < m; ++k)
                if (fixed(p + 1, k + 1))
                    for (int d = 0; d < S; ++d) rnext[k * S + d] = 0.0;
    }
    // dx_p from dx_(p+1) and y_p = D_p^-1 L_p^-1 (...) of the forward pass:
    // L_p^-T (y_p - W_p dx_(p+1))
    void backward_piece(std::size_t p) const {
        const int D = dim(), S = stride();
        const double* L = L_ + p * mm;
        const double* W = W_ + p * mm;
        double* y = dx_ + p * m * S;
        const double* next = y + m * S;
        for_lanes<WideLanes>(D, [&](auto v, int d) {
            decltype(v) yl[m] = {}, nl[m] = {};  // (initialised: GCC cannot see the loads fill them)
            for (int j = 0; j < m; ++j) {
                yl[j] = load_padded(y + j * S + d, v);
                nl[j] = load_padded(next + j * S + d, v);
            }
            for (int k = 0; k < m; ++k)
                for (int l = 0; l < m; ++l) yl[k] -= W[k * m + l] * nl[l];
            backward_lanes(L, yl);
            for (int j = 0; j < m; ++j) store_padded(y + j * S + d, yl[j]);
        });
    }

    // Solve dx = A^-1 (b - A x): the residual is formed piece by piece and eliminated as
    // soon as a node's rows are complete; the matrix is factored in the same pass unless
    // its factor was given.
    void sweep() {
        const int D = dim(), S = stride();
        double A[mm] = {}, Aa[mm] = {}, Ab[mm] = {}, B[mm] = {};  // blocks unused with a given factor
        double* rcur = r_;
        double* rnext = r_ + m * S;
        for (int j = 0; j < 2 * m * S; ++j) r_[j] = 0.0;
        for (int j = 0; j < mm; ++j) A[j] = 0.0;
        for (std::size_t p = 0; p < M_; ++p) {
            const Piece f = piece_at(p);
            const bool zero = start_zero(p);
            if (!factored_ || !zero) blocks(f, Aa, Ab, B);
            piece_residual(p, f, zero ? nullptr : Aa, Ab, B, rcur, rnext);
            if (fixed_any(p) || fixed_any(p + 1)) {
                if (!factored_) factor_piece<true>(p, A, Aa, Ab, B);
                forward_piece<true>(p, rcur, rnext);
            } else {  // the common interior piece: nothing to mask
                if (!factored_) factor_piece<false>(p, A, Aa, Ab, B);
                forward_piece<false>(p, rcur, rnext);
            }
            std::swap(rcur, rnext);
        }
        double* L = L_ + M_ * mm;
        if (!factored_) {
            mask(A, M_, M_);
            factor(M_, A, L);
        }
        double* y = dx_ + M_ * m * S;
        for_lanes<WideLanes>(D, [&](auto v, int d) {
            decltype(v) yl[m] = {};
            for (int j = 0; j < m; ++j) yl[j] = load_padded(rcur + j * S + d, v);
            forward_lanes(L, yl);
            pivots_lanes(L, yl);
            backward_lanes(L, yl);
            for (int j = 0; j < m; ++j) store_padded(y + j * S + d, yl[j]);
        });
        for (std::size_t p = M_; p-- > 0;) backward_piece(p);
    }

    const MinDerivativeInput& in_;
    std::size_t n_, M_;
    const int D_;
    const bool factored_;  // L_ and W_ were given (read only)
    double *L_, *W_, *x_, *dx_, *r_;
    std::uint8_t* nonzero_;
    // piece and node scales stored with a shared factor; a system of its own computes them
    // where they are used (a division and a few products: cheaper than the memory that
    // storing them for write() took, 96 bytes per segment)
    const double* pieces_ = nullptr;
    const double* units_ = nullptr;
};

// Local-time coefficients, the cost and the node derivatives from the solution; returns
// the relative optimality residual. The optimum's conditions are, at every node and
// free derivative j, continuity of derivative 2r-1-j (at an end: that derivative zero);
// each violation is measured in the node's scale, s^k |jump of y^(k)|, relative to the
// largest of those derivatives and the waypoint steps of the two pieces.
template <int R, int DD, bool WideLanes>
double NodeSystem<R, DD, WideLanes>::write(MinDerivativeOutput& out) const {
    const int D = dim(), S = stride();
    for (int d = 0; d < D; ++d) out.cost[d] = 0.0;
    if (out.residual_axes)
        for (int d = 0; d < D; ++d) out.residual_axes[d] = 0.0;
    for (std::size_t i = 0; i < n_; ++i) {
        double u[m];
        units_at(i, u);
        double* nd = out.node_derivatives + i * R * D;
        for (int d = 0; d < D; ++d) nd[d] = in_.waypoints[i * D + d];
        const bool any = fixed_any(i);
        for (int k = 1; k < R; ++k) {
            const double* x = x_ + (i * m + k - 1) * S;
            if (any && fixed(i, k))
                for (int d = 0; d < D; ++d) nd[k * D + d] = value(i, k, d);
            else
                for (int d = 0; d < D; ++d) nd[k * D + d] = x[d] * u[k - 1];
        }
    }
    double* left = r_;  // (m, S): derivatives r .. 2r-2 at the end of the previous piece
    double* step = r_ + m * S;  // (S,): its waypoint step (r_ holds 2 m S >= m S + S)
    double worst = 0.0;
    for (std::size_t p = 0; p < M_; ++p) {
        const Piece f = piece_at(p);
        const double* xa = x_ + p * m * S;
        const double* xb = xa + m * S;
        const double* nd = out.node_derivatives + p * R * D;
        double* cp = out.coefficients + p * K * D;
        const double invT = f.invT, unscale = f.unscale;  // T^(r - 1)
        double sa[K], sb[K];  // s^k (T^-k) at both nodes: local derivative k to node scale
        {
            const double ra = node_scale(p) * invT, rb = node_scale(p + 1) * invT;
            sa[0] = sb[0] = unscale;
            for (int k = 1; k < K; ++k) {
                sa[k] = sa[k - 1] * ra;
                sb[k] = sb[k - 1] * rb;
            }
        }
        bool free_here[R];  // the optimality conditions that hold at node p
        for (int j = 1; j < R; ++j) free_here[j] = !fixed(p, j);
        double scale[K];  // normalised coefficient j to local time, j >= R
        scale[R] = unscale;
        for (int j = 0; j < R; ++j) scale[R] *= invT;
        for (int j = R + 1; j < K; ++j) scale[j] = scale[j - 1] * invT;
        const double* w = in_.waypoints + p * D;
        for_lanes<WideLanes>(D, [&](auto v, int d) {
            using V = decltype(v);
            V h[K];  // normalised Hermite data times T^(1 - r); h[0], h[R] unused
            for (int k = 0; k < m; ++k) {
                h[k + 1] = load_padded(xa + k * S + d, v) * f.ea[k];
                h[R + k + 1] = load_padded(xb + k * S + d, v) * f.eb[k];
            }
            const V dy = load(w + D + d, v) - load(w + d, v);
            const V delta = dy * f.wT;
            V c[K];  // normalised upper coefficients times T^(1 - r)
            for (int i = 0; i < R; ++i) {
                V e = tab.upper[i][R] * delta;
                for (int k = 1; k < R; ++k) e += tab.upper[i][k] * h[k] + tab.upper[i][R + k] * h[R + k];
                c[R + i] = e;
            }
            for (int j = 0; j < R; ++j) store(cp + j * D + d, load(nd + j * D + d, v) * tab.inv_factorial[j]);
            for (int j = R; j < K; ++j) store(cp + j * D + d, c[j] * scale[j]);
            store(out.cost + d, load(out.cost + d, v) + upper_cost<R>(tab.q0, c) * invT);
            // the optimality conditions at node p (this piece's start) ...
            V big = magnitude(dy), jump{};
            if (p > 0) big = larger(big, magnitude(load_padded(step + d, v)));
            for (int j = 1; j < R; ++j) {
                if (!free_here[j]) continue;
                const int k = K - 1 - j;
                const V right = tab.fall[k][k] * c[k] * sa[k];
                const V other = p > 0 ? load_padded(left + (k - R) * S + d, v) : V{};
                big = larger(big, larger(magnitude(right), magnitude(other)));
                jump = larger(jump, magnitude(right - other));
            }
            const V e = jump / (big + std::numeric_limits<double>::min());
            for (int i = 0; i < width(v); ++i) {
                const double ei = lane(e, i);
                if (!(ei <= worst)) worst = ei;  // NaN wins
                if (out.residual_axes && !(ei <= out.residual_axes[d + i])) out.residual_axes[d + i] = ei;
            }
            // ... and this piece's end in the scale of node p + 1, for the next piece
            for (int k = R; k < K - 1; ++k) {
                V end{};
                for (int j = k; j < K; ++j) end += tab.fall[k][j] * c[j];
                store_padded(left + (k - R) * S + d, end * sb[k]);
            }
            store_padded(step + d, dy);
        });
    }
    // the natural conditions at a free last node
    for (int d = 0; d < D; ++d) {
        double big = std::fabs(step[d]), jump = 0.0;
        for (int j = 1; j < R; ++j) {
            if (fixed(M_, j)) continue;
            const double v = std::fabs(left[(K - 1 - j - R) * S + d]);
            big = std::max(big, v);
            jump = std::max(jump, v);
        }
        const double e = jump / (big + std::numeric_limits<double>::min());
        if (!(e <= worst)) worst = e;
        if (out.residual_axes && !(e <= out.residual_axes[d])) out.residual_axes[d] = e;
    }
    return worst;
}

// Solve in the node derivatives; returns the relative optimality residual of the result
// (NaN: not finite).
template <int R, int DD, bool WideLanes = false>
double solve_nodes(const MinDerivativeInput& in, MinDerivativeOutput& out, NodeWorkspace& ws,
                   const NodeWorkspace* factored = nullptr) {
    NodeSystem<R, DD, WideLanes> system(in, ws, factored);
    system.solve();
    return system.write(out);
}

// Factor the node system of `in` (its times and fixed mask; waypoints and values unused)
// into ws, for solve_nodes(..., factored = &ws) of every problem on those times.
template <int R>
void factor_nodes(const MinDerivativeInput& in, NodeWorkspace& ws) {
    NodeSystem<R, 0>(in, ws).factor_matrix(ws);
}

}  // namespace detail

}  // namespace quadtraj
