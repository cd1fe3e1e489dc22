// The minimum-derivative solve: the node-derivative system where it is accurate, the
// continuity system everywhere else.
//
// Two formulations of one problem (node_system.hpp, continuity_system.hpp):
// - in the node derivatives, a symmetric positive definite block-tridiagonal system with
//   (r-1) x (r-1) blocks shared by all axes, factored by block LDL^T: few operations,
//   but its condition grows with the order (about 3, 60 and 2.5e4 at equal durations for
//   r = 2, 3, 4, 1e15 at r = 8) and with the ratio of adjacent durations (~ q^(r-1));
// - in the normalised coefficients, the continuity conditions solved by banded LU with
//   partial pivoting: accurate at every order and ratio, about four times the work.
// The node system solves r = 2 .. 4 up to the adjacent-duration ratio where its error,
// measured against a 50-digit reference, stays at the level of the continuity system's
// (node_ratio_limit: below 2e-13 relative), and its result is kept when its optimality
// residual is below kNodeAccept; anything else goes to the continuity system.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include "continuity_system.hpp"
#include "min_derivative_data.hpp"
#include "node_system.hpp"
#include "node_system_wide.hpp"

namespace quadtraj {

// Which formulation solves a problem.
enum class Formulation { automatic = 0, nodes = 1, continuity = 2 };

// The buffers of one solve, reused across the problems of a batch (one per thread).
struct MinDerivativeWorkspace {
    NodeWorkspace nodes;
    BandedWorkspace banded;
    std::size_t bytes() const { return nodes.bytes() + banded.bytes(); }
};

namespace detail {

// largest adjacent-duration ratio up to which order r is given to the node system
inline double node_ratio_limit(int r) {
    switch (r) {
        case 2: return 1e6;  // 5e-16 up to 1e4
        case 3: return 20.0;  // 1.8e-13 at 20, 4e-13 at 30
        case 4: return 3.0;   // 1.2e-13 at 3, 1.3e-12 at 4
        default: return 0.0;
    }
}
constexpr double kNodeAccept = 1e-10;  // largest optimality residual of a kept node solve

inline double max_adjacent_ratio(const MinDerivativeInput& in) {
    double worst = 1.0;
    for (std::size_t i = 1; i + 1 < in.nodes; ++i) {
        const double a = in.times[i] - in.times[i - 1], b = in.times[i + 1] - in.times[i];
        const double q = a > b ? a / b : b / a;
        if (!(q <= worst)) worst = q;
    }
    return worst;
}

template <int R, int DD>
void solve_fixed(const MinDerivativeInput& in, MinDerivativeOutput& out, MinDerivativeWorkspace& ws,
                 Formulation how) {
    if constexpr (R >= 2) {
        if (how == Formulation::nodes ||
            (how == Formulation::automatic && max_adjacent_ratio(in) <= node_ratio_limit(R))) {
            double change = std::numeric_limits<double>::quiet_NaN();
            try {
                change = solve_nodes_dispatch<R, DD>(in, out, ws.nodes);
            } catch (const SingularSystem&) {
                if (how == Formulation::nodes) throw;
            }
            if (how == Formulation::nodes || change <= kNodeAccept) {
                out.residual = change;
                return;
            }
        }
    }
    out.residual = solve_continuity<R, DD>(in, out, ws.banded);
}

template <int R>
void solve_order(const MinDerivativeInput& in, MinDerivativeOutput& out, MinDerivativeWorkspace& ws,
                 Formulation how) {
    switch (in.dim) {  // the usual axis counts get unrolled loops
        case 1: return solve_fixed<R, 1>(in, out, ws, how);
        case 3: return solve_fixed<R, 3>(in, out, ws, how);
        case 4: return solve_fixed<R, 4>(in, out, ws, how);
        default: return solve_fixed<R, 0>(in, out, ws, how);
    }
}

}  // namespace detail

// Solve one problem; throws SingularSystem when a factorisation meets a zero (or, in the
// node system, non-positive) pivot. `ws` holds the buffers and may be reused for the
// next problem.
inline void solve_min_derivative(const MinDerivativeInput& in, MinDerivativeOutput& out, MinDerivativeWorkspace& ws,
                                 Formulation how = Formulation::automatic) {
    switch (in.order) {
        case 1: return detail::solve_order<1>(in, out, ws, how);
        case 2: return detail::solve_order<2>(in, out, ws, how);
        case 3: return detail::solve_order<3>(in, out, ws, how);
        case 4: return detail::solve_order<4>(in, out, ws, how);
        case 5: return detail::solve_order<5>(in, out, ws, how);
        case 6: return detail::solve_order<6>(in, out, ws, how);
        case 7: return detail::solve_order<7>(in, out, ws, how);
        case 8: return detail::solve_order<8>(in, out, ws, how);
        default: throw std::invalid_argument("order must be 1 .. 8");
    }
}

// Problems that share their times and fixed mask share the node system's matrix: it is
// factored once (factor_shared_times), then each problem is solved with that factor
// (solve_with_factor), with the same arithmetic as a solve of its own.

// Factor the node system of the times and fixed mask of `in` (its waypoints and values
// are not read) into `factor`; false when the node system does not take these times
// (order, duration ratio, a non-positive pivot).
inline bool factor_shared_times(const MinDerivativeInput& in, NodeWorkspace& factor) {
    if (in.order < 2 || in.order > 4 || !(detail::max_adjacent_ratio(in) <= detail::node_ratio_limit(in.order)))
        return false;
    try {
        switch (in.order) {
            case 2: detail::factor_nodes<2>(in, factor); break;
            case 3: detail::factor_nodes<3>(in, factor); break;
            default: detail::factor_nodes<4>(in, factor); break;
        }
    } catch (const SingularSystem&) {
        return false;
    }
    return true;
}

namespace detail {
template <int R>
double solve_factored(const MinDerivativeInput& in, MinDerivativeOutput& out, NodeWorkspace& ws,
                      const NodeWorkspace& factor) {
    switch (in.dim) {
        case 1: return solve_nodes<R, 1>(in, out, ws, &factor);
        case 3: return solve_nodes<R, 3>(in, out, ws, &factor);
        case 4: return solve_nodes<R, 4>(in, out, ws, &factor);
        default: return solve_nodes<R, 0>(in, out, ws, &factor);
    }
}
}  // namespace detail

// One problem on the times of `factor` (factor_shared_times of the same times and mask,
// read only: threads may share it); false when its residual is above kNodeAccept, and
// the problem is then to be solved on its own.
inline bool solve_with_factor(const MinDerivativeInput& in, MinDerivativeOutput& out, MinDerivativeWorkspace& ws,
                              const NodeWorkspace& factor) {
    switch (in.order) {
        case 2: out.residual = detail::solve_factored<2>(in, out, ws.nodes, factor); break;
        case 3: out.residual = detail::solve_factored<3>(in, out, ws.nodes, factor); break;
        default: out.residual = detail::solve_factored<4>(in, out, ws.nodes, factor); break;
    }
    return out.residual <= detail::kNodeAccept;
}

inline void solve_min_derivative(const MinDerivativeInput& in, MinDerivativeOutput& out,
                                 Formulation how = Formulation::automatic) {
    MinDerivativeWorkspace ws;
    solve_min_derivative(in, out, ws, how);
}

}  // namespace quadtraj
