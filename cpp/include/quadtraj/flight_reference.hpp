// What a flight tracks: reference rows (n + 1, 18) sampled at the control instants, the
// course helix evaluated here, or a piecewise polynomial through the compiled evaluation.
// A row is p, v, a, j, s (3 each, world ENU), yaw, yaw rate, yaw acceleration. The helix
// mirrors quadtraj.references.HelixReference operation by operation.
#pragma once

#include <cmath>
#include <cstddef>

#include "quadtraj/evaluate.hpp"

namespace quadtraj::flight {

constexpr int kRef = 18;  // p, v, a, j, s (3 each), yaw, yaw rate, yaw acceleration
constexpr double kPi = 3.141592653589793;  // the double nearest pi (Python's math.pi)

// The course helix: x + i y = R exp(i theta), z = H s, theta = 2 pi n s, s the rest-to-rest
// quintic of t / T; yaw zero. Times are clamped to [0, T].
struct Helix {
    double radius = 5.0, height = 2.5, duration = 12.0, turns = 1.0;
    double T_pow[5] = {1.0, 12.0, 144.0, 1728.0, 20736.0};  // pow(duration, k), set by init()

    void init() {
        for (int k = 1; k < 5; ++k) T_pow[k] = std::pow(duration, static_cast<double>(k));
    }

    void row(double t, double* r) const {
        const double T = duration;
        t = t < 0.0 ? 0.0 : (t > T ? T : t);  // clamped to [0, T]
        const double tau = t / T, t2 = tau * tau;
        double s[5] = {t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2),
                       60.0 * tau - 180.0 * t2 + 120.0 * t2 * tau, 60.0 - 360.0 * tau + 360.0 * t2,
                       -360.0 + 720.0 * tau};
        for (int k = 1; k < 5; ++k) s[k] = s[k] / T_pow[k];
        const double two_pi_n = 2.0 * kPi * turns;
        double th[5];
        for (int k = 0; k < 5; ++k) th[k] = two_pi_n * s[k];
        const double w1 = th[1], w2 = th[2], w3 = th[3], w4 = th[4];
        // P_k with d^k/dt^k exp(i theta) = P_k exp(i theta) (real, imaginary parts)
        const double w1sq = w1 * w1;
        const double P[5][2] = {
            {1.0, 0.0},
            {0.0, w1},
            {-w1sq, w2},
            {-(3.0 * w1 * w2), w3 - std::pow(w1, 3.0)},
            {-(4.0 * w1 * w3) - 3.0 * (w2 * w2) + std::pow(w1, 4.0), w4 - 6.0 * w1sq * w2},
        };
        const double zr = radius * std::cos(th[0]), zi = radius * std::sin(th[0]);
        for (int k = 0; k < 5; ++k) {
            r[3 * k] = P[k][0] * zr - P[k][1] * zi;
            r[3 * k + 1] = P[k][0] * zi + P[k][1] * zr;
            r[3 * k + 2] = height * s[k];
        }
        r[15] = r[16] = r[17] = 0.0;
    }
};

// A piecewise polynomial in ascending powers of local time (coefficients (M, K, D), D = 3
// with a constant yaw or D = 4 with yaw as the fourth axis), held outside its range.
struct Polynomial {
    const double* breaks = nullptr;
    std::size_t pieces = 0;
    const double* coef = nullptr;
    int K = 1, D = 3;
    double yaw = 0.0;

    void row(double t, double* r) const {
        double v[4];
        for (int k = 0; k < 5; ++k) {
            evaluate_piecewise(breaks, pieces, coef, K, D, &t, 1, k, true, v);
            for (int d = 0; d < 3; ++d) r[3 * k + d] = v[d];
            if (D == 4 && k < 3) r[15 + k] = v[3];
        }
        if (D != 4) {
            r[15] = yaw;
            r[16] = r[17] = 0.0;
        }
    }
};

enum class ReferenceKind { Sampled, Helix, Polynomial };

// What to track: rows (n + 1, 18) sampled at the control instants, or a reference evaluated here.
struct Reference {
    ReferenceKind kind = ReferenceKind::Sampled;
    const double* rows = nullptr;
    Helix helix;
    Polynomial polynomial;

    // The row at control instant k (time t): a pointer into `rows` when sampled, else
    // evaluated into `buf` (kRef entries).
    const double* row(std::size_t k, double t, double* buf) const {
        switch (kind) {
            case ReferenceKind::Sampled:
                return rows + k * kRef;
            case ReferenceKind::Helix:
                helix.row(t, buf);
                break;
            case ReferenceKind::Polynomial:
                polynomial.row(t, buf);
                break;
        }
        return buf;
    }
};

}  // namespace quadtraj::flight
