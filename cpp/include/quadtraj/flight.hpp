// Closed-loop flight of one quadrotor: the Newton-Euler rigid body (world ENU, body FLU,
// quaternion xyzw), the rotor mixer with clamped forces, classical RK4 under a zero-order
// hold with substeps, the near-hover PD and the geometric controllers, tracking a reference of
// flight_reference.hpp. Every formula mirrors the NumPy
// implementation operation by operation (quadtraj.vehicle.dynamics, quadtraj.control.pd,
// quadtraj.references), so that without contracted multiply-adds the two agree bit for bit.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "quadtraj/flight_reference.hpp"

namespace quadtraj::flight {

constexpr int kState = 13;

// The vehicle flown (mass, inertia, rotors), and the model of it the controller is given
// (model_mass, model_J): the same vehicle, or the nominal one when the flown vehicle is a
// perturbed copy (a robustness study: the controller does not know the perturbation).
struct Vehicle {
    double mass = 1.0, gravity = 9.81;
    double J[9] = {}, Jinv[9] = {};
    double model_mass = 1.0, model_J[9] = {};
    double mixer[4][4] = {};  // rotor forces from [thrust, M_x, M_y(, M_z)]
    double alloc[4][4] = {};  // [thrust, M_x, M_y(, M_z)] from rotor forces
    double fmin = 0.0, fmax = 1.0;
    double rotor_gain[4] = {1.0, 1.0, 1.0, 1.0};  // force produced per unit of clamped command
    bool yaw_from_rotors = false;
};

struct PDGains {
    double kp[3] = {}, kd[3] = {}, kp_att[3] = {}, kd_att[3] = {};
    bool tilt_compensation = false;
};

inline double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

// ---- the rigid body -------------------------------------------------------------------

// The derivative with f = u[0] / mass computed by the caller (once per held wrench). T is
// double, or a vector of lanes (flight_lockstep.hpp) with C holding per-lane constants
// mass, gravity, J and Jinv; every operation is per lane, so the lanes equal scalar runs.
template <class T, class C>
inline void rhs_t(const T* s, const T& f, const T* u, const C& c, T* d) {
    const T qx = s[6], qy = s[7], qz = s[8], qw = s[9];
    const T w0 = s[10], w1 = s[11], w2 = s[12];
    d[0] = s[3];
    d[1] = s[4];
    d[2] = s[5];
    d[3] = f * 2.0 * (qx * qz + qw * qy);
    d[4] = f * 2.0 * (qy * qz - qw * qx);
    d[5] = f * (1.0 - 2.0 * (qx * qx + qy * qy)) - c.gravity;
    const T qc0 = qy * w2 - qz * w1, qc1 = qz * w0 - qx * w2, qc2 = qx * w1 - qy * w0;
    d[6] = 0.5 * (qw * w0 + qc0);
    d[7] = 0.5 * (qw * w1 + qc1);
    d[8] = 0.5 * (qw * w2 + qc2);
    d[9] = -0.5 * (qx * w0 + qy * w1 + qz * w2);
    const auto* J = c.J;
    const T j0 = J[0] * w0 + J[1] * w1 + J[2] * w2;
    const T j1 = J[3] * w0 + J[4] * w1 + J[5] * w2;
    const T j2 = J[6] * w0 + J[7] * w1 + J[8] * w2;
    const T m0 = u[1] - (w1 * j2 - w2 * j1);
    const T m1 = u[2] - (w2 * j0 - w0 * j2);
    const T m2 = u[3] - (w0 * j1 - w1 * j0);
    const auto* Ji = c.Jinv;
    d[10] = Ji[0] * m0 + Ji[1] * m1 + Ji[2] * m2;
    d[11] = Ji[3] * m0 + Ji[4] * m1 + Ji[5] * m2;
    d[12] = Ji[6] * m0 + Ji[7] * m1 + Ji[8] * m2;
}

inline void rhs(const double* s, const double* u, const Vehicle& c, double* d) { rhs_t(s, u[0] / c.mass, u, c, d); }

// One RK4 step of length h from s into out (out may be s) with the wrench u held, before
// the quaternion is renormalised. The sum k2 + k3 is formed as soon as k3 is known, as the
// weighted sum k1 + 2 (k2 + k3) + k4 needs it (the same operations in the same order).
template <class T, class C>
inline void rk4_unnormalised(const T* s, T* out, const T* u, double h, const C& c) {
    T k1[kState], k23[kState], k[kState], y[kState];
    const double hh = 0.5 * h, h6 = h / 6.0;
    const T f = u[0] / c.mass;
    rhs_t(s, f, u, c, k1);
    for (int i = 0; i < kState; ++i) y[i] = s[i] + hh * k1[i];
    rhs_t(y, f, u, c, k23);
    for (int i = 0; i < kState; ++i) y[i] = s[i] + hh * k23[i];
    rhs_t(y, f, u, c, k);
    for (int i = 0; i < kState; ++i) {
        y[i] = s[i] + h * k[i];
        k23[i] = k23[i] + k[i];
    }
    rhs_t(y, f, u, c, k);
    for (int i = 0; i < kState; ++i) out[i] = s[i] + h6 * (k1[i] + 2.0 * k23[i] + k[i]);
}

template <class T, class C>
inline void rk4_unnormalised(T* s, const T* u, double h, const C& c) {
    rk4_unnormalised(s, s, u, h, c);
}

// The quaternion (entries 6..9) divided by its norm; false when the norm is zero (left as is).
inline bool normalise_quaternion(double* s) {
    const double n = std::sqrt(s[6] * s[6] + s[7] * s[7] + s[8] * s[8] + s[9] * s[9]);
    if (n == 0.0) return false;
    for (int i = 6; i < 10; ++i) s[i] = s[i] / n;
    return true;
}

// One RK4 step of length h with the wrench u held, then the quaternion renormalised.
// Returns false when the quaternion norm is zero (the state is left unnormalised).
inline bool rk4_step(double* s, const double* u, double h, const Vehicle& c) {
    rk4_unnormalised(s, u, h, c);
    return normalise_quaternion(s);
}

// Rotor forces for a commanded wrench: mixed, clamped to [fmin, fmax], times each rotor's
// gain (the force it produces per unit of command; 1 nominal, exact), and the wrench they
// apply; true if a rotor was clamped.
inline bool actuate(const double* cmd, const Vehicle& c, double* forces, double* wrench) {
    const int n_in = c.yaw_from_rotors ? 4 : 3;
    bool sat = false;
    for (int i = 0; i < 4; ++i) {
        double raw = c.mixer[i][0] * cmd[0];
        for (int j = 1; j < n_in; ++j) raw = raw + c.mixer[i][j] * cmd[j];
        const double clamped = clip(raw, c.fmin, c.fmax);
        sat = sat || (raw != clamped);
        forces[i] = c.rotor_gain[i] * clamped;
    }
    for (int i = 0; i < n_in; ++i) {
        double w = c.alloc[i][0] * forces[0];
        for (int j = 1; j < 4; ++j) w = w + c.alloc[i][j] * forces[j];
        wrench[i] = w;
    }
    if (!c.yaw_from_rotors) wrench[3] = cmd[3];
    return sat;
}

// ---- the controller -------------------------------------------------------------------

inline void quat_to_matrix(double qx, double qy, double qz, double qw, double* R) {
    const double xx = qx * qx, yy = qy * qy, zz = qz * qz;
    const double xy = qx * qy, xz = qx * qz, yz = qy * qz;
    const double wx = qw * qx, wy = qw * qy, wz = qw * qz;
    R[0] = 1.0 - 2.0 * (yy + zz);
    R[1] = 2.0 * (xy - wz);
    R[2] = 2.0 * (xz + wy);
    R[3] = 2.0 * (xy + wz);
    R[4] = 1.0 - 2.0 * (xx + zz);
    R[5] = 2.0 * (yz - wx);
    R[6] = 2.0 * (xz - wy);
    R[7] = 2.0 * (yz + wx);
    R[8] = 1.0 - 2.0 * (xx + yy);
}

// cos and sin of the reference yaw, computed again only when the yaw changes (bit for bit:
// the same calls on the same argument give the same values).
class YawTrig {
public:
    void at(double yaw) {
        std::uint64_t b;
        std::memcpy(&b, &yaw, sizeof b);
        if (!known_ || b != bits_) {
            known_ = true;
            bits_ = b;
            cos_ = std::cos(yaw);
            sin_ = std::sin(yaw);
        }
    }
    double cos() const { return cos_; }
    double sin() const { return sin_; }

private:
    bool known_ = false;
    std::uint64_t bits_ = 0;
    double cos_ = 1.0, sin_ = 0.0;
};

// The angle a taken into [-pi, pi]: a itself when it is inside (exact), else
// atan2(sin a, cos a) (quadtraj.control.pd wraps the same way).
inline double wrap_angle(double a) {
    if (a >= -kPi && a <= kPi) return a;
    return std::atan2(std::sin(a), std::cos(a));
}

// The paper's near-hover PD controller (its equations 5-8): commanded [thrust, M_x, M_y, M_z];
// trig holds cos and sin of the reference yaw r[15].
inline void pd_command(const double* s, const double* r, const Vehicle& c, const PDGains& k,
                       const YawTrig& trig, double* cmd) {
    double a[3];
    for (int i = 0; i < 3; ++i) a[i] = r[6 + i] + k.kd[i] * (r[3 + i] - s[3 + i]) + k.kp[i] * (r[i] - s[i]);
    const double g = c.gravity, psi_t = r[15];
    const double cp = trig.cos(), sp = trig.sin();
    const double phi_d = (a[0] * sp - a[1] * cp) / g;
    const double theta_d = (a[0] * cp + a[1] * sp) / g;
    double R[9];
    quat_to_matrix(s[6], s[7], s[8], s[9], R);
    const double phi = std::asin(clip(R[7], -1.0, 1.0));
    const double theta = std::atan2(-R[6], R[8]);
    const double psi = std::atan2(-R[1], R[4]);
    const double d_psi = psi_t - psi;
    const double e_psi = wrap_angle(d_psi);
    double u1 = c.model_mass * (g + a[2]);
    if (k.tilt_compensation) u1 = u1 / clip(R[8], 0.2, 1.0);
    const double u2[3] = {k.kp_att[0] * (phi_d - phi) + k.kd_att[0] * (0.0 - s[10]),
                          k.kp_att[1] * (theta_d - theta) + k.kd_att[1] * (0.0 - s[11]),
                          k.kp_att[2] * e_psi + k.kd_att[2] * (r[16] - s[12])};
    const double* J = c.model_J;
    cmd[0] = u1;
    cmd[1] = J[0] * u2[0] + J[1] * u2[1] + J[2] * u2[2];
    cmd[2] = J[3] * u2[0] + J[4] * u2[1] + J[5] * u2[2];
    cmd[3] = J[6] * u2[0] + J[7] * u2[1] + J[8] * u2[2];
}

// Gains of the geometric SE(3) controller (Lee et al. 2010) with flatness feed-forward.
struct GeometricGains {
    double kp[3] = {}, kd[3] = {}, k_att[3] = {}, k_rate[3] = {};
    bool feedforward = true;
};

inline double dot3(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

inline void cross3(const double* a, const double* b, double* o) {
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

inline double normalize3(const double* a, double* o) {
    const double n = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    for (int i = 0; i < 3; ++i) o[i] = a[i] / n;
    return n;
}

// The flatness map (quadtraj.vehicle.flatness.flat_core): body axes, mass-normalised thrust,
// body rates w and angular acceleration a from the thrust vector, jerk, snap and yaw (given by
// its cosine cy and sine sy).
inline void flat_core(const double* t_vec, const double* jerk, const double* snap, double cy, double sy,
                      double yaw_rate, double yaw_acc, double* xb, double* yb, double* zb, double* w_b,
                      double* a_b) {
    const double c = normalize3(t_vec, zb);
    const double xc[3] = {cy, sy, 0.0 * cy}, yc[3] = {-sy, cy, 0.0 * cy};
    double tmp[3];
    cross3(zb, xc, tmp);
    normalize3(tmp, yb);
    cross3(yb, zb, xb);
    const double cdot = dot3(zb, jerk);
    double h[3];
    for (int i = 0; i < 3; ++i) h[i] = 1.0 / c * (jerk[i] - cdot * zb[i]);
    const double p = -dot3(h, yb), q = dot3(h, xb);
    double xcdot[3];
    for (int i = 0; i < 3; ++i) xcdot[i] = yaw_rate * yc[i];
    const double xbxc = dot3(xb, xc), zbxc = dot3(zb, xc);
    const double r = (p * zbxc + dot3(yb, xcdot)) / xbxc;
    double w[3], zbdot[3], wz[3], v[3];
    for (int i = 0; i < 3; ++i) w[i] = p * xb[i] + q * yb[i] + r * zb[i];
    cross3(w, zb, zbdot);
    cross3(w, zbdot, wz);
    for (int i = 0; i < 3; ++i) v[i] = 1.0 / c * (snap[i] - 2.0 * cdot * zbdot[i]) - wz[i];
    const double ax = -dot3(yb, v), ay = dot3(xb, v);
    double ybdot[3], wyb[3], xcddot[3];
    cross3(w, yb, ybdot);
    for (int i = 0; i < 3; ++i) xcddot[i] = yaw_acc * yc[i] - yaw_rate * yaw_rate * xc[i];
    cross3(w, ybdot, wyb);
    const double az = (ax * zbxc + dot3(wyb, xc) + 2.0 * dot3(ybdot, xcdot) + dot3(yb, xcddot)) / xbxc;
    w_b[0] = p;
    w_b[1] = q;
    w_b[2] = r;
    a_b[0] = ax;
    a_b[1] = ay;
    a_b[2] = az;
}

// M v and M^T v for a row-major 3x3 M.
inline void mat_vec(const double* m, const double* v, double* o) {
    for (int i = 0; i < 3; ++i) o[i] = m[3 * i] * v[0] + m[3 * i + 1] * v[1] + m[3 * i + 2] * v[2];
}

inline void mat_t_vec(const double* m, const double* v, double* o) {
    for (int i = 0; i < 3; ++i) o[i] = m[i] * v[0] + m[3 + i] * v[1] + m[6 + i] * v[2];
}

// The geometric controller (quadtraj.control.geometric): commanded [thrust, M_x, M_y, M_z];
// trig holds cos and sin of the reference yaw r[15].
inline void geometric_command(const double* s, const double* r, const Vehicle& c, const GeometricGains& k,
                              const YawTrig& trig, double* cmd) {
    double t_vec[3];
    for (int i = 0; i < 3; ++i) t_vec[i] = r[6 + i] + k.kd[i] * (r[3 + i] - s[3 + i]) + k.kp[i] * (r[i] - s[i]);
    t_vec[2] = t_vec[2] + c.gravity;
    double xb[3], yb[3], zb[3], w_d[3], a_d[3];
    flat_core(t_vec, r + 9, r + 12, trig.cos(), trig.sin(), r[16], r[17], xb, yb, zb, w_d, a_d);
    double R[9];
    quat_to_matrix(s[6], s[7], s[8], s[9], R);
    cmd[0] = c.model_mass * (t_vec[0] * R[2] + t_vec[1] * R[5] + t_vec[2] * R[8]);
    const double Rd[9] = {xb[0], yb[0], zb[0], xb[1], yb[1], zb[1], xb[2], yb[2], zb[2]};
    auto e = [&](int i, int j) { return Rd[i] * R[j] + Rd[3 + i] * R[3 + j] + Rd[6 + i] * R[6 + j]; };
    const double e_rot[3] = {0.5 * (e(2, 1) - e(1, 2)), 0.5 * (e(0, 2) - e(2, 0)), 0.5 * (e(1, 0) - e(0, 1))};
    const double w[3] = {s[10], s[11], s[12]};
    double wd_b[3] = {0.0, 0.0, 0.0}, ad_b[3] = {0.0, 0.0, 0.0}, tmp[3];
    if (k.feedforward) {
        mat_vec(Rd, w_d, tmp);
        mat_t_vec(R, tmp, wd_b);
        mat_vec(Rd, a_d, tmp);
        mat_t_vec(R, tmp, ad_b);
    }
    double w_wd[3], acc[3], Jacc[3], Jw[3], gyro[3];
    cross3(w, wd_b, w_wd);
    for (int i = 0; i < 3; ++i) {
        const double e_w = w[i] - wd_b[i], ff = ad_b[i] - w_wd[i];
        acc[i] = -k.k_att[i] * e_rot[i] - k.k_rate[i] * e_w + ff;
    }
    mat_vec(c.model_J, acc, Jacc);
    mat_vec(c.model_J, w, Jw);
    cross3(w, Jw, gyro);
    for (int i = 0; i < 3; ++i) cmd[1 + i] = Jacc[i] + gyro[i];
}

// Which built-in controller flies, with its gains.
struct Controller {
    enum Kind { PD = 0, Geometric = 1 } kind = PD;
    PDGains pd;
    GeometricGains geometric;

    // The command for state s and reference row r; trig caches the reference yaw's cos and sin.
    void command(const double* s, const double* r, const Vehicle& c, YawTrig& trig, double* cmd) const {
        trig.at(r[15]);
        if (kind == PD)
            pd_command(s, r, c, pd, trig, cmd);
        else
            geometric_command(s, r, c, geometric, trig, cmd);
    }
};

// n doubles from src into the history dst with non-temporal stores where the processor has
// them (SSE2: every x86-64): a flight's histories (1.2 MB for the 12 s helix) are written once
// and read after the flight, so they bypass the caches instead of evicting what the loop reads.
// The values are copied exactly; history_fence() orders them before the flight's result.
inline void history_copy(const double* src, std::size_t n, double* dst) {
#if defined(__SSE2__) && defined(__x86_64__)
    for (std::size_t i = 0; i < n; ++i) {
        long long b;
        std::memcpy(&b, src + i, sizeof b);
        _mm_stream_si64(reinterpret_cast<long long*>(dst + i), b);
    }
#else
    std::copy(src, src + n, dst);
#endif
}

inline void history_fence() {
#if defined(__SSE2__) && defined(__x86_64__)
    _mm_sfence();
#endif
}

// ---- one flight -----------------------------------------------------------------------

// How a flight ended; the codes are shared with quadtraj.sim.
enum Status : int {
    Completed = 0,
    NotFinite = 1,
    PositionError = 2,
    BodyRate = 3,
    Crashed = 4,
    ZeroQuaternion = 5,
};

struct Settings {
    double t0 = 0.0, period = 0.002;
    int substeps = 1;
    std::size_t steps = 0;  // control periods
    double max_position_error = 100.0, max_body_rate = 200.0;
    bool has_ground = false;
    double ground_height = 0.0;
};

// The verdict on a state against the reference row r at the same instant.
inline int verdict(const double* s, const double* r, const Settings& st) {
    for (int i = 0; i < kState; ++i)
        if (!std::isfinite(s[i])) return NotFinite;
    const double ex = s[0] - r[0], ey = s[1] - r[1], ez = s[2] - r[2];
    if (ex * ex + ey * ey + ez * ez > st.max_position_error * st.max_position_error) return PositionError;
    if (s[10] * s[10] + s[11] * s[11] + s[12] * s[12] > st.max_body_rate * st.max_body_rate) return BodyRate;
    if (st.has_ground && s[2] < st.ground_height) return Crashed;
    return Completed;
}

// Histories of one flight; any pointer may be null (not recorded). Sizes: state
// (steps + 1, 13), command, wrench, forces (steps, 4), saturated (steps,), error
// (steps + 1, 3) the reference minus the actual position. With `stride` s > 1 the state is
// kept at the instants 0, s, 2 s, ... only (steps / s + 1 rows).
struct Record {
    std::size_t stride = 1;
    double* state = nullptr;
    double* command = nullptr;
    double* wrench = nullptr;
    double* forces = nullptr;
    bool* saturated = nullptr;
    double* error = nullptr;
};

struct Outcome {
    int status = Completed;
    std::size_t steps = 0;  // control periods flown with a valid state
    std::size_t saturation_count = 0;
    double final_state[kState] = {};
    double rms_error[3] = {}, max_error[3] = {}, max_error_time[3] = {};
};

// One control period under a zero-order hold: the command mixed and clamped into rotor
// forces and the wrench they apply (forces, wrench (4,)), then `substeps` RK4 steps of
// length h from s into next. Returns ZeroQuaternion if a quaternion norm vanished, else
// Completed; `sat` tells whether a rotor was clamped.
inline int step(const double* s, const double* cmd, const Vehicle& c, double h, int substeps, double* next,
                double* forces, double* wrench, bool& sat) {
    sat = actuate(cmd, c, forces, wrench);
    rk4_unnormalised(s, next, wrench, h, c);
    if (!normalise_quaternion(next)) return ZeroQuaternion;
    for (int j = 1; j < substeps; ++j)
        if (!rk4_step(next, wrench, h, c)) return ZeroQuaternion;
    return Completed;
}

// One flight in progress: its vehicle, controller and settings (copies, so that the loop keeps
// them apart from the state it writes), the state and the integration target of the current
// period (two buffers that swap roles each period), the command of the period and the running
// metrics. fly() drives one; fly_pair() (flight_lockstep.hpp) two at once.
struct Lane {
    Vehicle c;
    Controller k;
    Settings st;
    Record rec;
    Outcome out;
    double X[2][kState] = {}, cmd[4] = {}, f[4] = {}, w[4] = {}, sum2[3] = {0.0, 0.0, 0.0};
    std::size_t max_index[3] = {0, 0, 0};  // control instants of the largest errors
    std::size_t until_kept = 1, kept = 0;  // periods to the next kept state, states kept after the first
    YawTrig trig;
    int cur = 0;  // X[cur] is the state, X[1 - cur] the target of the period's integration
    bool sat = false, alive = true;

    Lane() = default;
    Lane(const Vehicle& vehicle, const Controller& controller, const Settings& settings, const Record& record)
        : c(vehicle), k(controller), st(settings), rec(record), until_kept(record.stride) {}

    double* s() { return X[cur]; }
    double* next() { return X[1 - cur]; }

    void track(std::size_t i, const double* row) {
        const double* x = X[cur];
        for (int d = 0; d < 3; ++d) {
            const double e = row[d] - x[d], a = std::fabs(e);
            if (rec.error) rec.error[3 * i + d] = e;
            sum2[d] += e * e;
            if (i == 0 || a > out.max_error[d]) {
                out.max_error[d] = a;
                max_index[d] = i;
            }
        }
    }

    // Start at x0 with the reference row r of instant 0.
    void start(const double* x0, const double* r) {
        std::copy(x0, x0 + kState, X[cur]);
        if (rec.state) std::copy(x0, x0 + kState, rec.state);
        track(0, r);
    }

    // The command for the period from the current state (reference row r), the rotor forces
    // and wrench.
    void control(const double* r) {
        k.command(X[cur], r, c, trig, cmd);
        sat = actuate(cmd, c, f, w);
    }

    // The period's substeps from the state into next(): Completed, or ZeroQuaternion when a
    // quaternion norm vanished.
    int integrate(double h) {
        double* x = X[1 - cur];
        rk4_unnormalised(X[cur], x, w, h, c);
        if (!normalise_quaternion(x)) return ZeroQuaternion;
        for (int j = 1; j < st.substeps; ++j)
            if (!rk4_step(x, w, h, c)) return ZeroQuaternion;
        return Completed;
    }

    // End period i, integrated into next() (code: Completed or ZeroQuaternion), against the
    // reference row of instant i + 1; false (and not alive) when the flight ends there.
    bool finish(std::size_t i, int code, const double* r_next) {
        const double* x = X[1 - cur];
        if (code == Completed) code = verdict(x, r_next, st);
        if (code != Completed) {
            out.status = code;
            alive = false;
            return false;
        }
        if (rec.command) history_copy(cmd, 4, rec.command + 4 * i);
        if (rec.wrench) history_copy(w, 4, rec.wrench + 4 * i);
        if (rec.forces) history_copy(f, 4, rec.forces + 4 * i);
        if (rec.saturated) rec.saturated[i] = sat;
        if (rec.state && --until_kept == 0) {  // every stride-th instant, counted (no division)
            until_kept = rec.stride;
            history_copy(x, kState, rec.state + kState * ++kept);
        }
        out.saturation_count += sat ? 1 : 0;
        cur = 1 - cur;
        out.steps = i + 1;
        track(i + 1, r_next);
        return true;
    }

    Outcome result() {
        history_fence();
        std::copy(X[cur], X[cur] + kState, out.final_state);
        for (int d = 0; d < 3; ++d) {
            out.rms_error[d] = std::sqrt(sum2[d] / static_cast<double>(out.steps + 1));
            out.max_error_time[d] = st.t0 + st.period * static_cast<double>(max_index[d]);
        }
        return out;
    }
};

// Fly a started lane from control period i0 (r: the reference row at instant i0) to the end.
inline void run(Lane& L, const Reference& ref, std::size_t i0, const double* r) {
    const double t0 = L.st.t0, period = L.st.period, h = period / L.st.substeps;
    const std::size_t steps = L.st.steps;
    double buf[2][kRef];
    for (std::size_t i = i0; i < steps; ++i) {
        L.control(r);
        const int code = L.integrate(h);
        const double* r_next = ref.row(i + 1, t0 + period * static_cast<double>(i + 1), buf[(i + 1) & 1]);
        if (!L.finish(i, code, r_next)) break;
        r = r_next;
    }
}

// Fly from x0 for st.steps control periods; stops at the first invalid state.
inline Outcome fly(const double* x0, const Reference& ref, const Vehicle& c, const Controller& k,
                   const Settings& st, const Record& rec) {
    Lane L(c, k, st, rec);
    double buf[kRef];
    const double* r = ref.row(0, st.t0, buf);
    L.start(x0, r);
    run(L, ref, 0, r);
    return L.result();
}

}  // namespace quadtraj::flight
