// Streaming banded LU with partial pivoting, for systems whose rows are produced in order.
//
// The matrix has at most KL nonzeros left of the diagonal and KU right of it in every row.
// Rows are requested from a generator as the elimination reaches them, so the matrix itself
// is never stored: only a window of KL + 1 active rows, the upper factor U (KL + KU + 1
// entries a row) and, for resolve(), the pivot choices and the KL multipliers of every
// step. Every right-hand side is known up front and eliminated with the rows.
// Cost: O(n KL (KL + KU)) flops, O(n (KL + KU)) memory.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <utility>
#include <vector>

namespace quadtraj {

// Raised when a pivot is exactly zero or not finite: the system is singular in floating point.
struct SingularSystem : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// One row of the system: nonzeros at columns first .. first + count - 1, and nrhs values.
template <class S>
struct RowViewT {
    std::size_t first = 0;
    int count = 0;
    const S* values = nullptr;
    const S* rhs = nullptr;
};
using RowView = RowViewT<double>;

// DD > 0 fixes the number of right-hand sides at compile time (0: given at run time).
template <int KL, int KU, int DD = 0>
class BandedSolver {
    static constexpr int width_ = KL + KU + 1;
    static constexpr int ring_ = width_ <= 2 ? 2 : width_ <= 4 ? 4 : width_ <= 8 ? 8 : width_ <= 16 ? 16 : 32;
    static constexpr std::size_t mask_ = ring_ - 1;
    static constexpr int slots_ = KL + 1;
    static_assert(width_ <= 32, "bandwidth too large");

public:
    BandedSolver(std::size_t n, int nrhs) : n_(n), nrhs_(DD > 0 ? DD : nrhs) {
        vals_.assign(static_cast<std::size_t>(slots_) * ring_, 0.0);
        rhs_.assign(static_cast<std::size_t>(slots_) * nrhs_, 0.0);
        upper_.assign(n_ * width_, 0.0);
        x_.assign(n_ * nrhs_, 0.0);
        pivot_.assign(n_, 0);
        lower_.assign(n_ * KL, 0.0);
    }

    // Factor and solve. `row(i, view)` fills the view of row i (called once per row, in order).
    // Afterwards solution(j, d) holds x.
    template <class RowFn>
    void solve(RowFn&& row) {
        const int nrhs = DD > 0 ? DD : nrhs_;
        int slot_of[slots_];
        int active = 0;
        std::size_t next_row = 0;
        RowView view;
        auto load = [&](int s) {
            row(next_row, view);
            double* v = &vals_[static_cast<std::size_t>(s) * ring_];
            for (int c = 0; c < ring_; ++c) v[c] = 0.0;
            for (int c = 0; c < view.count; ++c) v[(view.first + c) & mask_] = view.values[c];
            std::copy(view.rhs, view.rhs + nrhs, &rhs_[static_cast<std::size_t>(s) * nrhs]);
            ++next_row;
        };
        for (int s = 0; s < slots_ && next_row < n_; ++s) { load(s); slot_of[active++] = s; }
        for (std::size_t j = 0; j < n_; ++j) {
            // pivot: largest |entry| in column j among the active rows
            const std::size_t cj = j & mask_;
            int best = 0;
            double big = -1.0;
            for (int a = 0; a < active; ++a) {
                double m = std::fabs(vals_[static_cast<std::size_t>(slot_of[a]) * ring_ + cj]);
                if (m > big) { big = m; best = a; }
            }
            if (!(big > 0.0) || !std::isfinite(big)) throw SingularSystem("zero or non-finite pivot");
            const int ps = slot_of[best];
            pivot_[j] = static_cast<std::uint8_t>(best);
            double* lj = &lower_[j * KL];
            int li = 0;
            const double* pv = &vals_[static_cast<std::size_t>(ps) * ring_];
            const double* pr = &rhs_[static_cast<std::size_t>(ps) * nrhs];
            const double inv = 1.0 / pv[cj];
            for (int a = 0; a < active; ++a) {
                if (a == best) continue;
                double* v = &vals_[static_cast<std::size_t>(slot_of[a]) * ring_];
                const double l = v[cj] * inv;
                v[cj] = 0.0;  // the cell is reused by column j + ring
                lj[li++] = l;
                if (l == 0.0) continue;
                // whole ring: cells outside the live columns are zero in the pivot row
                for (int c = 0; c < ring_; ++c) v[c] -= l * pv[c];
                v[cj] = 0.0;
                double* r = &rhs_[static_cast<std::size_t>(slot_of[a]) * nrhs];
                for (int d = 0; d < nrhs; ++d) r[d] -= l * pr[d];
            }
            double* u = &upper_[j * width_];
            for (int c = 0; c < width_; ++c) u[c] = pv[(j + c) & mask_];
            std::copy(pr, pr + nrhs, &x_[j * nrhs]);
            // the pivot's slot takes the next row
            slot_of[best] = slot_of[--active];
            if (next_row < n_) { load(ps); slot_of[active++] = ps; }
        }
        back_substitute(x_.data());
    }

    // Solve A y = rhs with the factors of solve(): rhs (n, nrhs) in row order, overwritten
    // by y. Used for iterative refinement.
    void resolve(double* rhs) const {
        const int nrhs = DD > 0 ? DD : nrhs_;
        std::vector<double> work(static_cast<std::size_t>(slots_) * nrhs), y(n_ * nrhs);
        int slot_of[slots_];
        int active = 0;
        std::size_t next_row = 0;
        for (int s = 0; s < slots_ && next_row < n_; ++s, ++next_row) {
            std::copy(rhs + next_row * nrhs, rhs + (next_row + 1) * nrhs, &work[s * nrhs]);
            slot_of[active++] = s;
        }
        for (std::size_t j = 0; j < n_; ++j) {
            const int best = pivot_[j];
            const int ps = slot_of[best];
            const double* pr = &work[ps * nrhs];
            const double* lj = &lower_[j * KL];
            int li = 0;
            for (int a = 0; a < active; ++a) {
                if (a == best) continue;
                const double l = lj[li++];
                double* r = &work[slot_of[a] * nrhs];
                for (int d = 0; d < nrhs; ++d) r[d] -= l * pr[d];
            }
            std::copy(pr, pr + nrhs, &y[j * nrhs]);
            slot_of[best] = slot_of[--active];
            if (next_row < n_) {
                std::copy(rhs + next_row * nrhs, rhs + (next_row + 1) * nrhs, &work[ps * nrhs]);
                ++next_row;
                slot_of[active++] = ps;
            }
        }
        back_substitute(y.data());
        std::copy(y.begin(), y.end(), rhs);
    }

    // the solution x (n, nrhs), row-major
    std::vector<double>& solution() { return x_; }

private:
    void back_substitute(double* x) const {
        const int nrhs = DD > 0 ? DD : nrhs_;
        for (std::size_t jj = n_; jj-- > 0;) {
            const double* u = &upper_[jj * width_];
            double* xj = &x[jj * nrhs];
            const std::size_t last = std::min(n_ - 1, jj + width_ - 1);
            for (std::size_t c = jj + 1; c <= last; ++c) {
                const double a = u[c - jj];
                if (a == 0.0) continue;
                const double* xc = &x[c * nrhs];
                for (int d = 0; d < nrhs; ++d) xj[d] -= a * xc[d];
            }
            const double inv = 1.0 / u[0];
            for (int d = 0; d < nrhs; ++d) xj[d] *= inv;
        }
    }

    std::size_t n_;
    const int nrhs_;
    std::vector<double> vals_, rhs_, upper_, x_, lower_;
    std::vector<std::uint8_t> pivot_;
};

}  // namespace quadtraj
