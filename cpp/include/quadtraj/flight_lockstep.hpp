// Flights of one reference in lockstep: each keeps its own controller, mixer, verdict and
// metrics (scalar), while the RK4 steps of all run as one pass of vector arithmetic, one lane
// per flight: two lanes of SSE2 (every x86-64), or four of AVX where the processor has it
// (fly_quad_avx, chosen at run time: the build stays portable). Every vector operation is the
// IEEE operation of each lane, in the order of the scalar code, and nothing is contracted
// (-ffp-contract=off, no FMA target), so each flight equals fly() bit for bit (tested).
#pragma once

#include "quadtraj/flight.hpp"

namespace quadtraj::flight {

typedef double Pair __attribute__((vector_size(16)));
typedef double Quad __attribute__((vector_size(32)));

// The rigid-body constants of N vehicles, one per lane of V.
template <int N, class V>
struct VehicleLanes {
    V mass, gravity, J[9], Jinv[9];

    explicit VehicleLanes(const Lane* L) {
        for (int n = 0; n < N; ++n) {
            mass[n] = L[n].c.mass;
            gravity[n] = L[n].c.gravity;
            for (int i = 0; i < 9; ++i) {
                J[i][n] = L[n].c.J[i];
                Jinv[i][n] = L[n].c.Jinv[i];
            }
        }
    }
};

// out = the vector of get(L[n]) over the N lanes.
template <int N, class V, class Get>
inline void gather(Lane* L, Get get, V& out) {
    double v[N];
    for (int n = 0; n < N; ++n) v[n] = get(L[n]);
    std::memcpy(&out, v, sizeof out);
}

// The control periods of N started lanes from period 0 until every one has ended or the last
// period is flown; an ended lane is carried along in the vector arithmetic, its results unused.
template <int N, class V>
inline void run_lanes(Lane* L, const Reference& ref, const double* r, double (&rbuf)[2][kRef]) {
    const Settings& st = L[0].st;
    const VehicleLanes<N, V> c(L);
    const double h = st.period / st.substeps;
    for (std::size_t i = 0; i < st.steps; ++i) {
        bool any = false;
        for (int n = 0; n < N; ++n)
            if (L[n].alive) {
                L[n].control(r);
                any = true;
            }
        if (!any) return;
        V S[kState], W[4];
        for (int m = 0; m < kState; ++m) gather<N>(L, [m](Lane& a) { return a.s()[m]; }, S[m]);
        for (int m = 0; m < 4; ++m) gather<N>(L, [m](Lane& a) { return a.w[m]; }, W[m]);
        bool zero[N] = {};
        for (int j = 0; j < st.substeps; ++j) {
            rk4_unnormalised(S, W, h, c);
            const V n2 = S[6] * S[6] + S[7] * S[7] + S[8] * S[8] + S[9] * S[9];
            double q[N];
            for (int n = 0; n < N; ++n) {
                q[n] = std::sqrt(n2[n]);
                zero[n] = zero[n] || q[n] == 0.0;
            }
            V nq;
            std::memcpy(&nq, q, sizeof nq);
            for (int m = 6; m < 10; ++m) S[m] = S[m] / nq;
        }
        const double* r_next = ref.row(i + 1, st.t0 + st.period * static_cast<double>(i + 1), rbuf[(i + 1) & 1]);
        for (int n = 0; n < N; ++n) {
            if (!L[n].alive) continue;
            double* x = L[n].next();
            for (int m = 0; m < kState; ++m) x[m] = S[m][n];
            L[n].finish(i, zero[n] ? ZeroQuaternion : Completed, r_next);
        }
        r = r_next;
    }
}

// Fly N flights (the same reference and settings) from x0[n] with vehicle c[n], controller
// k[n] and record rec[n] into out[n]; V has N lanes.
template <int N, class V>
inline void fly_lanes(const double* const* x0, const Reference& ref, const Vehicle* const* c,
                      const Controller* const* k, const Settings& st, const Record* rec, Outcome* out) {
    Lane L[N] = {};
    double rbuf[2][kRef];
    const double* r = ref.row(0, st.t0, rbuf[0]);
    for (int n = 0; n < N; ++n) {
        L[n] = Lane(*c[n], *k[n], st, rec[n]);
        L[n].start(x0[n], r);
    }
    run_lanes<N, V>(L, ref, r, rbuf);
    for (int n = 0; n < N; ++n) out[n] = L[n].result();
}

// Two flights in the lanes of SSE2 vectors.
inline void fly_pair(const double* const* x0, const Reference& ref, const Vehicle* const* c,
                     const Controller* const* k, const Settings& st, const Record* rec, Outcome* out) {
    fly_lanes<2, Pair>(x0, ref, c, k, st, rec, out);
}

#if defined(__GNUC__) && defined(__x86_64__)
// Four flights in the lanes of AVX vectors; call only where have_avx(). Everything it calls is
// inlined into it (flatten), so compiled for AVX here and for the baseline elsewhere.
__attribute__((target("avx"), flatten)) inline void fly_quad_avx(const double* const* x0, const Reference& ref,
                                                                  const Vehicle* const* c, const Controller* const* k,
                                                                  const Settings& st, const Record* rec, Outcome* out) {
    fly_lanes<4, Quad>(x0, ref, c, k, st, rec, out);
}

inline bool have_avx() { return __builtin_cpu_supports("avx"); }
#else
inline void fly_quad_avx(const double* const*, const Reference&, const Vehicle* const*, const Controller* const*,
                         const Settings&, const Record*, Outcome*) {}

inline bool have_avx() { return false; }
#endif

}  // namespace quadtraj::flight
