// Two flights of one reference in lockstep: each keeps its own controller, mixer, verdict and
// metrics (scalar), while the RK4 steps of both run as one pass of two-lane vector arithmetic
// (SSE2 on x86-64). Every vector operation is the IEEE operation of each lane, in the order
// of the scalar code, so each flight equals fly() bit for bit (tested).
#pragma once

#include "quadtraj/flight.hpp"

namespace quadtraj::flight {

typedef double Pair __attribute__((vector_size(16)));

// The rigid-body constants of two vehicles, one per lane.
struct VehiclePair {
    Pair mass, gravity, J[9], Jinv[9];

    VehiclePair(const Vehicle& a, const Vehicle& b) : mass{a.mass, b.mass}, gravity{a.gravity, b.gravity} {
        for (int i = 0; i < 9; ++i) {
            J[i] = Pair{a.J[i], b.J[i]};
            Jinv[i] = Pair{a.Jinv[i], b.Jinv[i]};
        }
    }
};

inline Pair sqrt_pair(Pair x) { return Pair{std::sqrt(x[0]), std::sqrt(x[1])}; }

// The control periods of two started lanes from i0 while both fly; returns the period at
// which one ended (or st.steps), with r the reference row of that instant in rbuf.
inline std::size_t run_pair(Lane (&L)[2], const Reference& ref, const double*& r, double (&rbuf)[2][kRef]) {
    const Settings& st = L[0].st;
    const VehiclePair c(L[0].c, L[1].c);
    const double h = st.period / st.substeps;
    for (std::size_t i = 0; i < st.steps; ++i) {
        L[0].control(r);
        L[1].control(r);
        Pair S[kState], W[4];
        const double *sa = L[0].s(), *sb = L[1].s();
        for (int n = 0; n < kState; ++n) S[n] = Pair{sa[n], sb[n]};
        for (int n = 0; n < 4; ++n) W[n] = Pair{L[0].w[n], L[1].w[n]};
        bool zero[2] = {false, false};
        for (int j = 0; j < st.substeps; ++j) {
            rk4_unnormalised(S, W, h, c);
            const Pair nq = sqrt_pair(S[6] * S[6] + S[7] * S[7] + S[8] * S[8] + S[9] * S[9]);
            zero[0] = zero[0] || nq[0] == 0.0;
            zero[1] = zero[1] || nq[1] == 0.0;
            for (int n = 6; n < 10; ++n) S[n] = S[n] / nq;
        }
        double *na = L[0].next(), *nb = L[1].next();
        for (int n = 0; n < kState; ++n) {
            na[n] = S[n][0];
            nb[n] = S[n][1];
        }
        const double* r_next = ref.row(i + 1, st.t0 + st.period * static_cast<double>(i + 1), rbuf[(i + 1) & 1]);
        const bool a = L[0].finish(i, zero[0] ? ZeroQuaternion : Completed, r_next);
        const bool b = L[1].finish(i, zero[1] ? ZeroQuaternion : Completed, r_next);
        r = r_next;
        if (!a || !b) return i + 1;
    }
    return st.steps;
}

// Fly two flights (the same reference and settings) from x0a and x0b.
inline void fly_pair(const double* x0a, const double* x0b, const Reference& ref, const Vehicle& ca,
                     const Vehicle& cb, const Controller& ka, const Controller& kb, const Settings& st,
                     const Record& ra, const Record& rb, Outcome& oa, Outcome& ob) {
    Lane L[2] = {Lane(ca, ka, st, ra), Lane(cb, kb, st, rb)};
    double rbuf[2][kRef];
    const double* r = ref.row(0, st.t0, rbuf[0]);
    L[0].start(x0a, r);
    L[1].start(x0b, r);
    const std::size_t i = run_pair(L, ref, r, rbuf);
    for (Lane& lane : L)
        if (lane.alive && i < st.steps) run(lane, ref, i, r);
    oa = L[0].result();
    ob = L[1].result();
}

}  // namespace quadtraj::flight
