// The minimum-derivative solve: the node-derivative system where it is accurate, the
// continuity system everywhere else.
//
// Two formulations of one problem (node_system.hpp, continuity_system.hpp):
// - in the node derivatives, a symmetric positive definite block-tridiagonal system with
//   (r-1) x (r-1) blocks shared by all axes, factored by block Cholesky: few operations,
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

namespace quadtraj {

// Which formulation solves a problem.
enum class Formulation { automatic = 0, nodes = 1, continuity = 2 };

// The buffers of one solve, reused across the problems of a batch (one per thread).
struct MinDerivativeWorkspace {
    NodeWorkspace nodes;
    BandedWorkspace banded;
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
                change = solve_nodes<R, DD>(in, out, ws.nodes);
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

// B problems that share their times and fixed mask, solved as one problem with B D axes
// (one factorisation of the node system for all of them). Arrays as in the batch binding:
// waypoints (B, n, D), values (B, n, r-1, D), coefficients (B, M, 2r, D), cost (B, D),
// node derivatives (B, n, r, D), residual (B,). Returns false, with the outputs
// unspecified, when the node system does not take these problems (order, duration
// ratio, a residual above kNodeAccept): the caller then solves them one by one.
// output values per chunk of a shared-times batch
constexpr std::size_t kSharedChunkValues = 32768;

struct SharedTimesBatch {
    int order;
    std::size_t nodes, problems;
    int dim;
    const double* times;
    const double* waypoints;
    const std::uint8_t* fixed;
    const double* values;
    double *coefficients, *cost, *node_derivatives, *residual;
};

inline bool solve_shared_times_chunk(const SharedTimesBatch& b, MinDerivativeWorkspace& ws, Buffer<double>* scratch);

// In chunks of about kSharedChunkValues output values, so that the buffers stay small and
// are reused (measured: fresh buffers of a whole 10^4-problem batch cost more in page
// faults than the solve).
inline bool solve_shared_times(const SharedTimesBatch& b, MinDerivativeWorkspace& ws, Buffer<double>* scratch) {
    const std::size_t D = static_cast<std::size_t>(b.dim), r = static_cast<std::size_t>(b.order);
    const std::size_t per = b.nodes * 2 * r * D;  // about a problem's outputs
    const std::size_t chunk = std::max<std::size_t>(1, kSharedChunkValues / std::max<std::size_t>(per, 1));
    for (std::size_t lo = 0; lo < b.problems; lo += chunk) {
        SharedTimesBatch part = b;
        part.problems = std::min(chunk, b.problems - lo);
        part.waypoints = b.waypoints + lo * b.nodes * D;
        part.values = b.values + lo * b.nodes * (r - 1) * D;
        part.coefficients = b.coefficients + lo * (b.nodes - 1) * 2 * r * D;
        part.cost = b.cost + lo * D;
        part.node_derivatives = b.node_derivatives + lo * b.nodes * r * D;
        part.residual = b.residual + lo;
        if (!solve_shared_times_chunk(part, ws, scratch)) return false;
    }
    return true;
}

inline bool solve_shared_times_chunk(const SharedTimesBatch& b, MinDerivativeWorkspace& ws, Buffer<double>* scratch) {
    const int r = b.order, m = r - 1, K = 2 * r, D = b.dim;
    const std::size_t n = b.nodes, M = n - 1, B = b.problems, W = B * static_cast<std::size_t>(D);
    if (r < 2 || r > 4 || W > static_cast<std::size_t>(std::numeric_limits<int>::max())) return false;
    MinDerivativeInput probe{r, n, D, b.times, nullptr, nullptr, nullptr};
    if (!(detail::max_adjacent_ratio(probe) <= detail::node_ratio_limit(r))) return false;
    // the axes of all problems side by side: (n, B D), (n, m, B D), ...
    const std::size_t sizes[] = {n * W, n * m * W, M * K * W, W, n * r * W, W};
    double* buf[6];
    for (int i = 0; i < 6; ++i) buf[i] = scratch[i].grown(sizes[i]);
    auto gather = [&](const double* from, double* to, std::size_t rows) {  // (B, rows, D) -> (rows, B D)
        for (std::size_t p = 0; p < B; ++p)
            for (std::size_t i = 0; i < rows; ++i)
                for (int d = 0; d < D; ++d) to[i * W + p * D + d] = from[(p * rows + i) * D + d];
    };
    auto scatter = [&](const double* from, double* to, std::size_t rows) {  // the reverse
        for (std::size_t p = 0; p < B; ++p)
            for (std::size_t i = 0; i < rows; ++i)
                for (int d = 0; d < D; ++d) to[(p * rows + i) * D + d] = from[i * W + p * D + d];
    };
    gather(b.waypoints, buf[0], n);
    if (b.fixed) gather(b.values, buf[1], n * m);
    MinDerivativeInput in{r, n, static_cast<int>(W), b.times, buf[0], b.fixed, buf[1]};
    MinDerivativeOutput out{buf[2], buf[3], buf[4], 0.0, buf[5]};
    double worst = 0.0;
    switch (r) {
        case 2: worst = detail::solve_nodes<2, 0>(in, out, ws.nodes); break;
        case 3: worst = detail::solve_nodes<3, 0>(in, out, ws.nodes); break;
        default: worst = detail::solve_nodes<4, 0>(in, out, ws.nodes); break;
    }
    if (!(worst <= detail::kNodeAccept)) return false;
    scatter(buf[2], b.coefficients, M * K);
    scatter(buf[4], b.node_derivatives, n * r);
    for (std::size_t p = 0; p < B; ++p) {
        double res = 0.0;
        for (int d = 0; d < D; ++d) {
            b.cost[p * D + d] = buf[3][p * D + d];
            res = std::max(res, buf[5][p * D + d]);
        }
        b.residual[p] = res;
    }
    return true;
}

inline void solve_min_derivative(const MinDerivativeInput& in, MinDerivativeOutput& out,
                                 Formulation how = Formulation::automatic) {
    MinDerivativeWorkspace ws;
    solve_min_derivative(in, out, ws, how);
}

}  // namespace quadtraj
