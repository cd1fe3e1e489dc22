// The data of a minimum-derivative problem as the compiled solvers see it.
#pragma once

#include <cstddef>
#include <cstdint>

#include "buffer.hpp"

namespace quadtraj {

// One problem's data; arrays are row-major and owned by the caller.
struct MinDerivativeInput {
    int order = 4;                        // r
    std::size_t nodes = 0;                // n = M + 1
    int dim = 1;                          // D
    const double* times = nullptr;        // (n,)
    const double* waypoints = nullptr;    // (n, D)
    const std::uint8_t* fixed = nullptr;  // (n, r-1): derivative k fixed at node i; or nullptr:
    const double* values = nullptr;       // (n, r-1, D): values of the fixed derivatives
    // with fixed == nullptr: every derivative 1 .. r-1 zero (rest) or free at each end, and
    // nothing fixed at interior nodes (values unused)
    bool start_rest = true;
    bool end_rest = true;
};

struct MinDerivativeOutput {
    double* coefficients = nullptr;      // (M, 2r, D), ascending powers of local time
    double* cost = nullptr;              // (D,)
    double* node_derivatives = nullptr;  // (n, r, D)
    double residual = 0.0;               // estimated relative error (see the solvers)
    double* residual_axes = nullptr;     // (D,) or nullptr: the same per axis (node system)
};

// The buffers of a solve in the node derivatives.
struct NodeWorkspace {
    Buffer<double> factor, coupling, x, dx, scratch;
    Buffer<std::uint8_t> nonzero;  // per node: the start point x is not zero there
    Buffer<double> pieces, units;  // of a factor shared by problems: per-piece and per-node scales
    std::size_t bytes() const {
        return factor.bytes() + coupling.bytes() + x.bytes() + dx.bytes() + scratch.bytes() + nonzero.bytes() +
               pieces.bytes() + units.bytes();
    }
};

namespace detail {

constexpr double falling(int j, int k) {  // j! / (j - k)!
    double out = 1.0;
    for (int i = 0; i < k; ++i) out *= static_cast<double>(j - i);
    return out;
}

// c^T Q0 c over the upper coefficients c[R .. 2R-1] (the lower ones do not enter the cost);
// V is double, or two axes at a time (lanes.hpp)
template <int R, class V = double>
inline V upper_cost(const double (&q0)[2 * R][2 * R], const V* c) {
    V cost{};
    for (int j = R; j < 2 * R; ++j) {  // Q0 symmetric: the diagonal, and twice the lower triangle
        V row = 0.5 * q0[j][j] * c[j];
        for (int l = R; l < j; ++l) row += q0[j][l] * c[l];
        cost += c[j] * row;
    }
    return 2.0 * cost;
}

}  // namespace detail

}  // namespace quadtraj
