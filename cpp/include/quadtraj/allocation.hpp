// Time allocation: the segment durations T minimising E(T) + w sum T, where E is the
// optimal minimum-derivative cost at those durations, subject to lo <= T <= hi and
// optionally sum T = S ("equal") or sum T <= S ("upper").
//
// One method at every size: a projected (active-set) Newton method in u = log T (the cost
// behaves like T^(1-2r), so steps in u are better scaled).
// - The gradient is exact: dE/dT by the envelope theorem (duration_gradient, evaluate.hpp)
//   after one solve (solve_min_derivative, min_derivative.hpp) in one reused workspace.
// - With no fixed total, a secant search on the common time scale comes first, started at
//   the optimum of the homogeneous model E ~ a^(1-2r): a few solves.
// - The Hessian is approximated by coloured forward differences of that gradient (Curtis,
//   Powell and Reid, 1974): columns 2b + 1 apart share one perturbation, so 2b + 1 solves
//   give every entry within b of the diagonal; when M <= 2b + 1 every column is perturbed
//   alone and the Hessian is dense. The true Hessian is dense, its entries decaying by
//   about half per step away from the diagonal: b = `band` near the optimum, 1 while the
//   KKT residual is above kFarResidual and the tridiagonal steps have not stalled
//   (kFarStalls in a row on the total without halving the residual). It is symmetrised, takes the
//   curvature of the total in u (its multiplier times T_i on the diagonal), is scaled to a
//   unit diagonal (Jacobi) and, when not positive definite, shifted by a multiple of the
//   identity until it is.
// - Segments on a bound whose multiplier pushes outwards stay there; on the others the
//   step solves the Newton system, bordered by the linearised total sum T_i d_i = 0 when it
//   is fixed or its upper bound reached (released when the border's multiplier is
//   negative). A segment on a bound whose step points outward is held as well and the step
//   solved again without it (Bertsekas, 1982).
// - The step is searched along the projection arc P(T exp(alpha d)), P the clip to the box
//   and, for the total, a common factor of the free durations still inside it (fit_total),
//   from alpha = 1 (less where a duration would change by more than exp(kMaxLogStep))
//   down by halves: accepted on sufficient decrease of the objective
//   (Armijo), or, where the objective changes only at rounding level, when the KKT
//   residual decreases.
// - The Hessian is kept for the next step while a full step at least halves the KKT
//   residual and the active set and band stay the same (fewer solves near the optimum).
// - Each solve inside the loop may take the node system up to a larger duration ratio than
//   the dispatcher (AllocationEnergy::inner_node_ratio, checked by its residual); the
//   returned durations are solved again, validated, by the caller.
// - Durations whose adjacent ratio exceeds the planner's limit are refused (the search
//   halves its step), and so are points whose solve fails its checks (non-finite, a
//   singular system, a residual above the planner's tolerance).
// The KKT residual is the one of quadtraj.planning.allocation_solver.kkt_residual; the loop
// stops at `target` (or when no step makes progress, or at `max_iterations`).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "allocation_kernels.hpp"
#include "evaluate.hpp"
#include "min_derivative.hpp"

namespace quadtraj {

// Why the loop stopped.
enum class AllocationStop {
    converged = 0,        // KKT residual <= target
    no_progress = 1,      // no step along the search arc was accepted
    ratio_limit = 2,      // a difference step crossed the planner's duration-ratio limit
    iterations = 3,       // max_iterations reached
    all_fixed = 4,        // every segment on an active bound (and not stationary)
    start_refused = 5,    // the solve at the start failed its checks
};

// The problem of one allocation, validated by the caller; arrays row-major, caller-owned.
struct AllocationProblem {
    MinDerivativeInput solve;          // times unused (set per evaluation)
    const double* table = nullptr;     // (2r, 2r): N of duration_gradient
    double start_time = 0.0;           // s
    double weight = 0.0;               // w, units of E per second
    std::size_t segments = 0;          // M
    const double* lo = nullptr;        // (M,) s
    const double* hi = nullptr;        // (M,) s
    TotalKind kind = TotalKind::none;
    double total = 0.0;                // S, s (kind != none)
    double ratio_limit = 1e300;        // largest accepted adjacent-duration ratio
    double solve_tolerance = 1e-9;     // largest accepted solve residual
    double target = 1e-7;              // KKT residual at which the loop stops
    int max_iterations = 200;
    int band = 4;                      // half-bandwidth b of the difference Hessian
};

struct AllocationOutcome {
    AllocationStop stop = AllocationStop::iterations;
    int iterations = 0;
    int evaluations = 0;   // solves
    int hessians = 0;      // difference Hessians formed
    double residual = 0.0; // KKT residual at the returned durations
    double objective = 0.0;
};


// E, dE/dT at durations, in one workspace; counts the solves.
class AllocationEnergy {
public:
    explicit AllocationEnergy(const AllocationProblem& p) : p_(p) {
        const std::size_t M = p.segments, n = M + 1, r = static_cast<std::size_t>(p.solve.order),
                          D = static_cast<std::size_t>(p.solve.dim);
        times_.assign(n, 0.0);
        coef_.assign(M * 2 * r * D, 0.0);
        cost_.assign(D, 0.0);
        nodes_.assign(n * r * D, 0.0);
        dur_.assign(M, 0.0);
    }

    // f = E + w sum t and g = dE/dT + w (M,); false (outputs unspecified) when refused.
    bool operator()(const double* t, double& f, double* g) {
        const std::size_t M = p_.segments;
        if (!alloc::within_ratio(t, M, p_.ratio_limit)) return false;
        times_[0] = p_.start_time;
        double sum = 0.0;
        for (std::size_t i = 0; i < M; ++i) {
            times_[i + 1] = times_[i] + t[i];
            sum += t[i];
        }
        MinDerivativeInput in = p_.solve;
        in.times = times_.data();
        MinDerivativeOutput out{coef_.data(), cost_.data(), nodes_.data(), 0.0};
        ++count;
        if (!solve_inner(in, out)) return false;
        double e = 0.0;
        for (int d = 0; d < p_.solve.dim; ++d) e += cost_[static_cast<std::size_t>(d)];
        // the durations as the planner sees them (differences of the node times)
        for (std::size_t i = 0; i < M; ++i) dur_[i] = times_[i + 1] - times_[i];
        duration_gradient(dur_.data(), M, coef_.data(), p_.solve.order, p_.solve.dim, p_.table, g);
        for (std::size_t i = 0; i < M; ++i) {
            if (!std::isfinite(g[i])) return false;
            g[i] += p_.weight;
        }
        f = e + p_.weight * sum;
        return std::isfinite(f);
    }

    int count = 0;

private:
    // Inside the loop the node system is tried further than the dispatcher takes it
    // (kInnerNodeRatio), kept when its own residual is below 1e-10 (at snap it is about 13
    // times faster than the continuity system at 1000 pieces); the returned durations are
    // solved again by the validated path.
    static double inner_node_ratio(int r) { return r == 2 ? 1e6 : (r == 3 ? 100.0 : (r == 4 ? 10.0 : 0.0)); }

    bool solve_inner(const MinDerivativeInput& in, MinDerivativeOutput& out) {
        const double q = detail::max_adjacent_ratio(in);
        if (q <= inner_node_ratio(in.order) && q > detail::node_ratio_limit(in.order)) {
            try {
                solve_min_derivative(in, out, ws_, Formulation::nodes);
                if (out.residual <= detail::kNodeAccept) return true;
            } catch (const SingularSystem&) {
            }
        }
        try {
            solve_min_derivative(in, out, ws_);
        } catch (const SingularSystem&) {
            return false;
        }
        return out.residual <= p_.solve_tolerance;
    }

    const AllocationProblem& p_;
    MinDerivativeWorkspace ws_;
    std::vector<double> times_, coef_, cost_, nodes_, dur_;
};

// The projected Newton loop in u = log T; t (M,) holds the start (inside the box,
// admissible, on the total when "equal") and receives the result.
class AllocationSolver {
public:
    explicit AllocationSolver(const AllocationProblem& p)
        : p_(p), energy_(p), M_(p.segments), band_(static_cast<std::size_t>(std::max(p.band, 1))) {
        const std::size_t bmax = band_;
        for (auto* v : {&g_, &gt_, &g1_, &trial_, &probe_, &d_, &x1_, &x2_, &step_}) v->assign(M_, 0.0);
        scale_.assign(M_, 1.0);
        free_.assign(M_, 1);
        free_prev_.assign(M_, 2);
        fit_.assign(M_, 0);
        // the widest band: b, or M - 1 when the Hessian is dense (M <= 2b + 1)
        const std::size_t widest = M_ <= 2 * bmax + 1 ? std::max<std::size_t>(M_, 1) - 1 : bmax;
        raw_.assign(M_ * (2 * std::max(widest, bmax) + 1), 0.0);
        factor_.assign(M_ * (std::max(widest, bmax) + 1), 0.0);
    }

    AllocationOutcome run(double* t) {
        AllocationOutcome out;
        double f = 0.0;
        if (!energy_(t, f, g_.data())) {
            out.stop = AllocationStop::start_refused;
            out.evaluations = energy_.count;
            return out;
        }
        prescale(t, f);
        double nu = 0.0;
        double res = alloc::kkt_residual(g_.data(), p_.weight, t, p_.lo, p_.hi, M_, p_.kind, p_.total, &nu);
        bool have_factor = false;
        std::size_t used_band = 0;
        out.stop = AllocationStop::iterations;
        for (int it = 0; it < p_.max_iterations; ++it) {
            if (res <= p_.target) {
                out.stop = AllocationStop::converged;
                break;
            }
            const bool equality = choose_active_set(t, nu);
            if (std::none_of(free_.begin(), free_.end(), [](std::uint8_t v) { return v != 0; })) {
                out.stop = AllocationStop::all_fixed;
                break;
            }
            // far from the optimum a tridiagonal Hessian (3 solves) steers as well, until
            // it stalls (kFarStalls steps in a row on the total without halving the residual:
            // seen on courses pressed against their total); from then on the full band
            const std::size_t want = res > kFarResidual && narrow_ ? 1 : band_;
            if (!have_factor || free_ != free_prev_ || want != used_band) {
                set_band(want);
                if (!difference_hessian(t)) {
                    out.stop = AllocationStop::ratio_limit;
                    break;
                }
                factorise(t, equality ? nu : 0.0);
                ++out.hessians;
                free_prev_ = free_;
                used_band = want;
            } else if (held_) {  // the kept factor was of fewer segments: all of free_ again
                factorise(t, equality ? nu : 0.0);
            }
            newton_step(t, equality);
            held_ = hold_outward_steps(t, equality, nu);
            ++out.iterations;
            double f_new = f, res_new = res, nu_new = nu, alpha = 0.0;
            if (!search(t, f, res, f_new, res_new, nu_new, alpha)) {
                if (fresh_) {
                    out.stop = AllocationStop::no_progress;
                    break;
                }
                have_factor = false;  // a kept Hessian: form it again at this point
                continue;
            }
            const double ratio = res_new / res;
            if (used_band == 1 && band_ > 1) {  // kFarStalls narrow steps on the total in a row
                stalls_ = equality && ratio > 0.5 ? stalls_ + 1 : 0;
                if (stalls_ >= kFarStalls) narrow_ = false;
            }
            std::copy(trial_.begin(), trial_.end(), t);
            g_.swap(gt_);
            f = f_new;
            res = res_new;
            nu = nu_new;
            // keep the Hessian while a full step at least halves the residual
            have_factor = alpha == 1.0 && ratio <= 0.5;
            fresh_ = false;
        }
        out.evaluations = energy_.count;
        out.residual = res;
        out.objective = f;
        return out;
    }

private:
    static constexpr double kFarResidual = 0.3;
    static constexpr int kFarStalls = 6;
    static constexpr double kMaxLogStep = 3.0;

    void set_band(std::size_t want) {
        dense_ = M_ <= 2 * want + 1;
        b_ = dense_ ? (M_ > 0 ? M_ - 1 : 0) : want;
    }

    // The common factor of the durations first (with no fixed total): a secant search on
    // d f / d log a from the optimum of the homogeneous model E ~ a^(1-2r) (exact at rest
    // to rest), a few solves that put a poor start at the right time scale.
    void prescale(double* t, double& f) {
        if (p_.kind == TotalKind::equal || !(p_.weight > 0.0)) return;
        const int r = p_.solve.order;
        auto slope = [&](const double* x, const double* g) {  // d f / d log a, unclipped
            double s = 0.0;
            for (std::size_t i = 0; i < M_; ++i)
                if (x[i] > p_.lo[i] * (1.0 + 1e-9) && x[i] < p_.hi[i] * (1.0 - 1e-9)) s += x[i] * g[i];
            return s;
        };
        double sum = 0.0;
        for (std::size_t i = 0; i < M_; ++i) sum += t[i];
        const double e = f - p_.weight * sum;
        if (!(e > 0.0)) return;
        double s_prev = 0.0, d_prev = slope(t, g_.data());
        double s = std::log((2 * r - 1) * e / (p_.weight * sum)) / (2 * r);
        for (int k = 0; k < 6 && std::isfinite(s); ++k) {
            double total = 0.0;
            for (std::size_t i = 0; i < M_; ++i) {
                trial_[i] = std::clamp(std::exp(s) * t[i], p_.lo[i], p_.hi[i]);
                total += trial_[i];
            }
            if (p_.kind == TotalKind::upper && total > p_.total) {
                std::copy(t, t + M_, trial_.begin());
                alloc::fit_total(trial_.data(), p_.lo, p_.hi, M_, p_.total);
            }
            double ft = 0.0;
            if (!energy_(trial_.data(), ft, gt_.data())) break;
            const double d = slope(trial_.data(), gt_.data());
            if (ft < f) {
                std::copy(trial_.begin(), trial_.end(), t);
                g_.swap(gt_);
                f = ft;
            }
            if (std::abs(d) <= 1e-3 * std::abs(ft) || d == d_prev) break;
            const double s_new = s - d * (s - s_prev) / (d - d_prev);
            s_prev = s;
            d_prev = d;
            s = s_new;
        }
    }

    // Segments on a bound with an outward multiplier stay fixed; returns whether the total
    // enters the step: always when it is fixed, and when its upper bound is reached (the
    // step then keeps it only while its multiplier is positive, see newton_step).
    bool choose_active_set(const double* t, double nu) {
        double sum = 0.0;
        for (std::size_t i = 0; i < M_; ++i) sum += t[i];
        const bool equality = p_.kind == TotalKind::equal ||
                              (p_.kind == TotalKind::upper && sum >= p_.total * (1.0 - 1e-9));
        const double v = equality ? nu : 0.0;
        for (std::size_t i = 0; i < M_; ++i) {
            const bool at_lo = t[i] <= p_.lo[i] * (1.0 + 1e-9) && g_[i] + v > 0.0;
            const bool at_hi = t[i] >= p_.hi[i] * (1.0 - 1e-9) && g_[i] + v < 0.0;
            free_[i] = !(at_lo || at_hi);
        }
        return equality;
    }

    // raw_[i * (2b + 1) + (j - i + b)] ~ d (t_i g_i) / d u_j for |i - j| <= b, free j.
    bool difference_hessian(const double* t) {
        const std::size_t W = 2 * b_ + 1, period = dense_ ? M_ : W;
        constexpr double h = 1e-6;
        std::fill(raw_.begin(), raw_.begin() + static_cast<std::ptrdiff_t>(M_ * W), 0.0);
        for (std::size_t c = 0; c < period; ++c) {
            bool any = false;
            std::copy(t, t + M_, probe_.begin());
            for (std::size_t j = c; j < M_; j += period) {
                if (!free_[j]) continue;
                any = true;
                step_[j] = t[j] * std::exp(h) > p_.hi[j] ? -h : h;
                probe_[j] = t[j] * std::exp(step_[j]);
            }
            if (!any) continue;
            double f1 = 0.0;
            bool ok = energy_(probe_.data(), f1, g1_.data());
            if (!ok) {  // the other side
                for (std::size_t j = c; j < M_; j += period) {
                    if (!free_[j]) continue;
                    step_[j] = -step_[j];
                    probe_[j] = t[j] * std::exp(step_[j]);
                }
                ok = energy_(probe_.data(), f1, g1_.data());
            }
            if (!ok) return false;
            for (std::size_t j = c; j < M_; j += period) {
                if (!free_[j]) continue;
                const std::size_t i0 = j > b_ ? j - b_ : 0, i1 = std::min(M_ - 1, j + b_);
                for (std::size_t i = i0; i <= i1; ++i)
                    raw_[i * W + (j + b_ - i)] = (probe_[i] * g1_[i] - t[i] * g_[i]) / step_[j];
            }
        }
        fresh_ = true;
        return true;
    }

    // The symmetrised, Jacobi-scaled Hessian of the Lagrangian on the free segments
    // (identity on the fixed ones), shifted until its Cholesky factorisation succeeds. In
    // u = log T the total sum exp(u_i) is curved: its multiplier nu adds nu t_i on the diagonal.
    void factorise(const double* t, double nu) {
        const std::size_t W = 2 * b_ + 1, w = b_ + 1;
        auto h = [&](std::size_t i, std::size_t j) {  // symmetrised entry, |i - j| <= b
            const double v = 0.5 * (raw_[i * W + (j + b_ - i)] + raw_[j * W + (i + b_ - j)]);
            return i == j ? v + nu * t[i] : v;
        };
        double ref = 0.0;
        for (std::size_t i = 0; i < M_; ++i)
            if (free_[i]) ref = std::max(ref, std::abs(h(i, i)));
        for (std::size_t i = 0; i < M_; ++i) {
            const double hii = std::abs(h(i, i));
            const double use = hii > 1e-12 * ref ? hii : (ref > 0.0 ? 1e-12 * ref : 1.0);
            scale_[i] = 1.0 / std::sqrt(use);
        }
        for (double shift = 0.0;; shift = shift == 0.0 ? 1e-10 : shift * 10.0) {
            for (std::size_t i = 0; i < M_; ++i) {
                for (std::size_t k = 0; k < w; ++k) {
                    double v = 0.0;
                    if (k <= i) {
                        const std::size_t j = i - k;
                        if (free_[i] && free_[j]) v = h(i, j) * scale_[i] * scale_[j];
                        else if (k == 0) v = 1.0;
                    }
                    factor_[i * w + k] = v;
                }
                if (free_[i]) factor_[i * w] += shift;
            }
            if (alloc::band_cholesky(factor_.data(), M_, b_) || shift > 1e12) return;
        }
    }

    // d (in u) = S s, s the Newton step in the scaled variables, bordered by the
    // linearised total sum t_i d_i = 0 when `equality`. On a reached upper bound of the
    // total the border stays only while its multiplier mu is positive (mu < 0: the step
    // without it shortens the course to first order, and the bound is released).
    void newton_step(const double* t, bool equality) {
        for (std::size_t i = 0; i < M_; ++i) {
            x1_[i] = free_[i] ? -t[i] * g_[i] * scale_[i] : 0.0;
            x2_[i] = free_[i] ? t[i] * scale_[i] : 0.0;
        }
        alloc::band_solve(factor_.data(), M_, b_, x1_.data());
        double mu = 0.0;
        if (equality) {
            alloc::band_solve(factor_.data(), M_, b_, x2_.data());
            double bx1 = 0.0, bx2 = 0.0;
            for (std::size_t i = 0; i < M_; ++i)
                if (free_[i]) {
                    bx1 += t[i] * scale_[i] * x1_[i];
                    bx2 += t[i] * scale_[i] * x2_[i];
                }
            mu = bx2 != 0.0 ? bx1 / bx2 : 0.0;
            if (p_.kind == TotalKind::upper && mu < 0.0) equality = false;
        }
        for (std::size_t i = 0; i < M_; ++i)
            d_[i] = free_[i] ? scale_[i] * (x1_[i] - (equality ? mu * x2_[i] : 0.0)) : 0.0;
    }

    // A free segment on a bound that the step would take outside it is held there as well,
    // and the step is solved again without it, until no such segment is left (Bertsekas,
    // 1982): without this the projection clips it and the fitted total can turn the arc
    // away from descent. Returns whether any was held (free_ then has fewer segments).
    bool hold_outward_steps(const double* t, bool equality, double nu) {
        bool held = false;
        for (std::size_t round = 0; round < M_; ++round) {
            bool changed = false;
            std::size_t left = 0;
            for (std::size_t i = 0; i < M_; ++i) {
                if (!free_[i]) continue;
                const bool out_lo = t[i] <= p_.lo[i] * (1.0 + 1e-9) && d_[i] < 0.0;
                const bool out_hi = t[i] >= p_.hi[i] * (1.0 - 1e-9) && d_[i] > 0.0;
                if (out_lo || out_hi) {
                    free_[i] = 0;
                    changed = true;
                } else {
                    ++left;
                }
            }
            if (!changed) break;
            held = true;
            if (left == 0) {  // nothing left to move: no step
                std::fill(d_.begin(), d_.end(), 0.0);
                break;
            }
            factorise(t, equality ? nu : 0.0);
            newton_step(t, equality);
        }
        return held;
    }

    // trial_ = P(t exp(alpha d)): the box, then the total (a common factor of the free ones)
    void project(const double* t, double alpha) {
        double sum = 0.0, fixed = 0.0;
        for (std::size_t i = 0; i < M_; ++i) {
            trial_[i] = free_[i] ? std::clamp(t[i] * std::exp(alpha * d_[i]), p_.lo[i], p_.hi[i]) : t[i];
            sum += trial_[i];
            if (!free_[i]) fixed += t[i];
        }
        const bool fit = (p_.kind == TotalKind::equal && sum != p_.total) ||
                         (p_.kind == TotalKind::upper && sum > p_.total);
        if (!fit) return;
        // the factor moves the free segments inside the box; those the step took to a
        // bound stay there (else they would leave it again with the factor)
        bool any = false;
        for (std::size_t i = 0; i < M_; ++i) {
            fit_[i] = free_[i] && trial_[i] > p_.lo[i] && trial_[i] < p_.hi[i];
            any = any || fit_[i];
            if (free_[i] && !fit_[i]) fixed += trial_[i];
        }
        if (!any) {
            fixed = 0.0;
            for (std::size_t i = 0; i < M_; ++i)
                if (!free_[i]) fixed += t[i];
        }
        alloc::fit_total(trial_.data(), p_.lo, p_.hi, M_, p_.total - fixed, any ? fit_.data() : free_.data());
    }

    bool search(const double* t, double f, double res, double& f_new, double& res_new, double& nu_new,
                double& alpha_out) {
        // no segment's duration changes by more than a factor exp(kMaxLogStep) in one step: where
        // the energy is nearly flat along a segment its Newton step is huge, and halving from
        // the full step would not reach the model's region within the search's 40 halvings
        double longest = 0.0;
        for (std::size_t i = 0; i < M_; ++i) longest = std::max(longest, std::abs(d_[i]));
        double alpha = longest > kMaxLogStep ? kMaxLogStep / longest : 1.0;
        for (int k = 0; k < 40; ++k, alpha *= 0.5) {
            project(t, alpha);
            double moved = 0.0, slope = 0.0;
            for (std::size_t i = 0; i < M_; ++i) {
                moved = std::max(moved, std::abs(trial_[i] - t[i]) / t[i]);
                slope += g_[i] * (trial_[i] - t[i]);
            }
            if (moved < 1e-15) return false;
            double ft = 0.0;
            if (!energy_(trial_.data(), ft, gt_.data())) continue;
            double nut = 0.0;
            const double rt = alloc::kkt_residual(gt_.data(), p_.weight, trial_.data(), p_.lo, p_.hi, M_, p_.kind,
                                                  p_.total, &nut);
            const bool armijo = ft <= f + 1e-4 * std::min(slope, 0.0) && ft < f;
            const bool rounding = ft <= f + 1e-13 * std::abs(f) && rt < res;
            if (armijo || rounding) {
                f_new = ft;
                res_new = rt;
                nu_new = nut;
                alpha_out = alpha;
                return true;
            }
        }
        return false;
    }

    const AllocationProblem& p_;
    AllocationEnergy energy_;
    std::size_t M_, band_;
    bool dense_ = true;
    std::size_t b_ = 0;
    bool fresh_ = false;
    int stalls_ = 0;      // narrow steps in a row that did not halve the residual
    bool narrow_ = true;  // the tridiagonal Hessian has not stalled
    bool held_ = false;  // the last factor left out segments held by hold_outward_steps
    std::vector<double> g_, gt_, g1_, trial_, probe_, d_, x1_, x2_, step_, scale_, raw_, factor_;
    std::vector<std::uint8_t> free_, free_prev_, fit_;
};

// Optimise the durations t (M,) in place (see the header).
inline AllocationOutcome allocate_durations(const AllocationProblem& p, double* t) {
    AllocationSolver solver(p);
    return solver.run(t);
}

}  // namespace quadtraj
