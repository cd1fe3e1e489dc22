// The node system with three or four axes per vector, compiled for AVX and chosen at run
// time where the processor has it (the default build stays portable x86-64: SSE2).
//
// Each entry point is a function compiled for the "avx2" target with every call inside it
// inlined (flatten), so the whole solve is AVX code while the rest of the module is not;
// a processor without AVX2 never reaches it. The lanes round as scalar operations do
// (no fused multiply-adds: -ffp-contract=off, and the target does not include FMA), so
// both paths return the same bits (tests/planning/test_plan_fast_path.py). Solves with a
// shared factor (plan_batch on common times) keep the portable lanes: their batch is
// already below its target, and a third copy of the solver would lengthen the build.
#pragma once

#include <atomic>

#include "node_system.hpp"

namespace quadtraj::detail {

// GCC only: it inlines the whole solve into the AVX2 function (checked: no 32-byte value
// crosses into code built for the baseline); Clang was not checked, so it builds the
// portable lanes alone.
#if (defined(__x86_64__) || defined(__i386__)) && defined(__GNUC__) && !defined(__clang__)
#define QUADTRAJ_WIDE_NODES 1
template <int R, int DD>
__attribute__((target("avx2"), flatten)) double solve_nodes_wide(const MinDerivativeInput& in,
                                                                   MinDerivativeOutput& out, NodeWorkspace& ws) {
    return solve_nodes<R, DD, true>(in, out, ws);
}
#endif

// Whether the processor has AVX2 (and this build the wide lanes).
inline bool wide_nodes_supported() {
#ifdef QUADTRAJ_WIDE_NODES
    return __builtin_cpu_supports("avx2");
#else
    return false;
#endif
}
inline std::atomic<bool>& wide_nodes_switch() {
    static std::atomic<bool> on{wide_nodes_supported()};
    return on;
}
// Whether solve_nodes_wide runs: supported, and not turned off by set_wide_nodes.
inline bool wide_nodes_enabled() { return wide_nodes_switch().load(std::memory_order_relaxed); }
// Turn the wide lanes on (where supported) or off, for tests and benchmarks (both give the
// same bits); returns the previous setting.
inline bool set_wide_nodes(bool on) {
    return wide_nodes_switch().exchange(on && wide_nodes_supported(), std::memory_order_relaxed);
}

// solve_nodes<R, DD> of one problem, wide where that pays (three or four axes) and runs.
template <int R, int DD>
double solve_nodes_dispatch(const MinDerivativeInput& in, MinDerivativeOutput& out, NodeWorkspace& ws) {
#ifdef QUADTRAJ_WIDE_NODES
    if constexpr (DD == 3 || DD == 4)
        if (wide_nodes_enabled()) return solve_nodes_wide<R, DD>(in, out, ws);
#endif
    return solve_nodes<R, DD>(in, out, ws);
}

}  // namespace quadtraj::detail
