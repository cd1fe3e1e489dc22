// Streaming banded LU with partial pivoting, for systems whose rows are produced in order.
//
// The matrix has at most KL nonzeros left of the diagonal and KU right of it in every row.
// Rows are pulled from a generator as the elimination reaches them, so the matrix itself
// is never stored: only a window of KL + 1 active rows, the upper factor U (KL + KU + 1
// entries a row) and, for resolve(), the pivot choices and the KL multipliers of every
// step. Every right-hand side is known up front and eliminated with the rows.
// Cost: O(n KL (KL + KU)) flops, O(n (KL + KU)) memory. The buffers live in a
// BandedWorkspace that a caller reuses across many systems (a batch), so that solving a
// small system allocates nothing once the workspace has grown to its size.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "buffer.hpp"

namespace quadtraj {

// One row of the system: nonzeros at columns first .. first + count - 1, and nrhs values.
struct RowView {
    std::size_t first = 0;
    int count = 0;
    const double* values = nullptr;
    const double* rhs = nullptr;
};

// The buffers of a BandedSolver.
struct BandedWorkspace {
    Buffer<double> window, window_rhs, upper, x, lower, work, correction;
    Buffer<std::uint8_t> pivot;
    std::size_t bytes() const {
        return window.bytes() + window_rhs.bytes() + upper.bytes() + x.bytes() + lower.bytes() + work.bytes() +
               correction.bytes() + pivot.bytes();
    }
};

// DD > 0 fixes the number of right-hand sides at compile time (0: given at run time).
template <int KL, int KU, int DD = 0>
class BandedSolver {
    static constexpr int width_ = KL + KU + 1;
    static constexpr int ring_ = width_ <= 2 ? 2 : width_ <= 4 ? 4 : width_ <= 8 ? 8 : width_ <= 16 ? 16 : 32;
    static constexpr std::size_t mask_ = ring_ - 1;
    static constexpr int slots_ = KL + 1;
    static_assert(width_ <= 32, "bandwidth too large");

public:
    BandedSolver(BandedWorkspace& ws, std::size_t n, int nrhs) : n_(n), nrhs_(DD > 0 ? DD : nrhs) {
        const std::size_t m = n_ * static_cast<std::size_t>(nrhs_);
        vals_ = ws.window.grown(static_cast<std::size_t>(slots_) * ring_);
        rhs_ = ws.window_rhs.grown(static_cast<std::size_t>(slots_) * nrhs_);
        upper_ = ws.upper.grown(n_ * width_);
        x_ = ws.x.grown(m);
        lower_ = ws.lower.grown(n_ * KL);
        work_ = ws.work.grown(static_cast<std::size_t>(slots_) * nrhs_);
        pivot_ = ws.pivot.grown(n_);
    }

    // Factor and solve. `rows.next(view)` fills the view of the next row (called n times,
    // in order). Afterwards solution() holds x, (n, nrhs) row-major.
    template <class Rows>
    void solve(Rows& rows) {
        const int nrhs = DD > 0 ? DD : nrhs_;
        int slot_of[slots_];
        int active = 0;
        std::size_t next_row = 0;
        RowView view;
        auto load = [&](int s) {
            rows.next(view);
            double* v = vals_ + static_cast<std::size_t>(s) * ring_;
            for (int c = 0; c < ring_; ++c) v[c] = 0.0;
            for (int c = 0; c < view.count; ++c) v[(view.first + c) & mask_] = view.values[c];
            double* r = rhs_ + static_cast<std::size_t>(s) * nrhs;
            for (int d = 0; d < nrhs; ++d) r[d] = view.rhs[d];
            ++next_row;
        };
        for (int s = 0; s < slots_ && next_row < n_; ++s) { load(s); slot_of[active++] = s; }
        for (std::size_t j = 0; j < n_; ++j) {
            // pivot: largest |entry| in column j among the active rows
            const std::size_t cj = j & mask_;
            int best = 0;
            double big = -1.0;
            for (int a = 0; a < active; ++a) {
                const double m = std::fabs(vals_[static_cast<std::size_t>(slot_of[a]) * ring_ + cj]);
                if (m > big) { big = m; best = a; }
            }
            if (!(big > 0.0) || !std::isfinite(big)) throw SingularSystem("zero or non-finite pivot");
            const int ps = slot_of[best];
            pivot_[j] = static_cast<std::uint8_t>(best);
            double* lj = lower_ + j * KL;
            int li = 0;
            const double* pv = vals_ + static_cast<std::size_t>(ps) * ring_;
            const double* pr = rhs_ + static_cast<std::size_t>(ps) * nrhs;
            const double inv = 1.0 / pv[cj];
            for (int a = 0; a < active; ++a) {
                if (a == best) continue;
                double* __restrict v = vals_ + static_cast<std::size_t>(slot_of[a]) * ring_;
                const double l = v[cj] * inv;
                lj[li++] = l;
                if (l == 0.0) continue;
                // whole ring: cells outside the live columns are zero in the pivot row
                eliminate<ring_>(v, pv, l);
                eliminate<DD>(rhs_ + static_cast<std::size_t>(slot_of[a]) * nrhs, pr, l, nrhs);
            }
            // clear column j in the rows that stay: the cell is reused by column j + ring
            for (int a = 0; a < active; ++a) vals_[static_cast<std::size_t>(slot_of[a]) * ring_ + cj] = 0.0;
            double* u = upper_ + j * width_;
            u[0] = inv;  // the pivot is kept as its reciprocal
            for (int c = 1; c < width_; ++c) u[c] = pv[(j + c) & mask_];
            double* xj = x_ + j * nrhs;
            for (int d = 0; d < nrhs; ++d) xj[d] = pr[d];
            // the pivot's slot takes the next row
            slot_of[best] = slot_of[--active];
            if (next_row < n_) { load(ps); slot_of[active++] = ps; }
        }
        back_substitute(x_);
    }

    // Solve A y = rhs with the factors of solve(): rhs (n, nrhs) in row order, overwritten
    // by y. Used for iterative refinement.
    void resolve(double* rhs) {
        const int nrhs = DD > 0 ? DD : nrhs_;
        int slot_of[slots_];
        int active = 0;
        std::size_t next_row = 0;
        for (int s = 0; s < slots_ && next_row < n_; ++s, ++next_row) {
            std::copy(rhs + next_row * nrhs, rhs + (next_row + 1) * nrhs, work_ + s * nrhs);
            slot_of[active++] = s;
        }
        for (std::size_t j = 0; j < n_; ++j) {
            const int best = pivot_[j];
            const int ps = slot_of[best];
            const double* pr = work_ + ps * nrhs;
            const double* lj = lower_ + j * KL;
            int li = 0;
            for (int a = 0; a < active; ++a) {
                if (a == best) continue;
                eliminate<DD>(work_ + slot_of[a] * nrhs, pr, lj[li++], nrhs);
            }
            // row j of rhs was read into the window already (rows are read ahead of j)
            std::copy(pr, pr + nrhs, rhs + j * nrhs);
            slot_of[best] = slot_of[--active];
            if (next_row < n_) {
                std::copy(rhs + next_row * nrhs, rhs + (next_row + 1) * nrhs, work_ + ps * nrhs);
                ++next_row;
                slot_of[active++] = ps;
            }
        }
        back_substitute(rhs);
    }

    // the solution x (n, nrhs), row-major
    double* solution() { return x_; }

private:
    // row -= l * pivot over N entries (N = 0: `count` entries, given at run time)
    template <int N>
    static void eliminate(double* __restrict row, const double* __restrict pivot, double l, int count = N) {
        const int size = N > 0 ? N : count;
        for (int c = 0; c < size; ++c) row[c] -= l * pivot[c];
    }

    void back_substitute(double* x) const {
        const int nrhs = DD > 0 ? DD : nrhs_;
        for (std::size_t jj = n_; jj-- > 0;) {
            const double* u = upper_ + jj * width_;
            double* xj = x + jj * nrhs;
            if (jj + width_ <= n_) {  // a full row of U: the widths known at compile time
                for (int c = 1; c < width_; ++c) eliminate<DD>(xj, x + (jj + c) * nrhs, u[c], nrhs);
            } else {
                const int last = static_cast<int>(n_ - 1 - jj);
                for (int c = 1; c <= last; ++c) eliminate<DD>(xj, x + (jj + c) * nrhs, u[c], nrhs);
            }
            const double inv = u[0];
            for (int d = 0; d < nrhs; ++d) xj[d] *= inv;
        }
    }

    std::size_t n_;
    const int nrhs_;
    double *vals_, *rhs_, *upper_, *x_, *lower_, *work_;
    std::uint8_t* pivot_;
};

}  // namespace quadtraj
