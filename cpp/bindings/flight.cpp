// The flight functions of the compiled core: closed-loop flights (one, or a batch over
// threads), reference rows, and the rigid-body model for Python controllers.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/tuple.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <mutex>
#include <new>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "quadtraj/flight.hpp"
#include "quadtraj/flight_lockstep.hpp"

#include "common.hpp"

namespace quadtraj::bind {
using namespace nb::literals;

namespace {

// ==== flight (closed-loop simulation) ====================================================
// Flat arrays from quadtraj.sim._native: vehicle (69,) = [mass, g, J (9), J^-1 (9),
// mixer (4x4, zero padded), allocation (4x4, zero padded), f_min, f_max, yaw_from_rotors,
// rotor gains (4), the controller's model: mass, J (9)] (69 entries);
// controller kind 0 PD with gains (13,) = [kp (3), kd (3), kp_att (3), kd_att (3), tilt], kind 1
// geometric with [kp (3), kd (3), k_attitude (3), k_rate (3), feedforward]; settings (8,) = [t0,
// period, substeps, steps, max_position_error, max_body_rate, has_ground, ground_height];
// reference: kind 0 rows (n + 1, 18), 1 helix (4,) = [radius, height, duration, turns],
// 2 polynomial (breaks (M + 1,), coefficients (M, K, 3 or 4), constant yaw).

namespace fl = quadtraj::flight;



// body(b) for b in [0, N) over `threads` threads, each taking the next flight when done
// (flights differ in length when some end early); the first exception is rethrown.
template <class Body>
void for_each_flight(std::size_t N, int threads, Body&& body) {
    const std::size_t T = std::max<std::size_t>(1, std::min<std::size_t>(N, static_cast<std::size_t>(std::max(threads, 1))));
    if (T == 1) {
        for (std::size_t b = 0; b < N; ++b) body(b);
        return;
    }
    std::atomic<std::size_t> next{0};
    std::vector<std::exception_ptr> errors(T);
    std::vector<std::thread> pool;
    for (std::size_t w = 0; w < T; ++w) {
        pool.emplace_back([&, w] {
            try {
                for (std::size_t b = next++; b < N; b = next++) body(b);
            } catch (...) {
                errors[w] = std::current_exception();
                next = N;
            }
        });
    }
    for (auto& t : pool) t.join();
    for (auto& e : errors)
        if (e) std::rethrow_exception(e);
}

fl::Vehicle flight_vehicle_at(const double* p) {
    fl::Vehicle c;
    c.mass = p[0];
    c.gravity = p[1];
    std::copy(p + 2, p + 11, c.J);
    std::copy(p + 11, p + 20, c.Jinv);
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            c.mixer[i][j] = p[20 + 4 * i + j];
            c.alloc[i][j] = p[36 + 4 * i + j];
        }
    c.fmin = p[52];
    c.fmax = p[53];
    c.yaw_from_rotors = p[54] != 0.0;
    std::copy(p + 55, p + 59, c.rotor_gain);
    c.model_mass = p[59];
    std::copy(p + 60, p + 69, c.model_J);
    return c;
}

constexpr std::size_t kVehicle = 69;

fl::Vehicle flight_vehicle(In<1> v) {
    if (v.shape(0) != kVehicle) throw std::invalid_argument("flight: the vehicle array must have 69 entries");
    return flight_vehicle_at(v.data());
}

// A controller from its kind and 13 gains at p.
fl::Controller flight_controller_at(int kind, const double* p) {
    fl::Controller k;
    if (kind == 0) {
        std::copy(p, p + 3, k.pd.kp);
        std::copy(p + 3, p + 6, k.pd.kd);
        std::copy(p + 6, p + 9, k.pd.kp_att);
        std::copy(p + 9, p + 12, k.pd.kd_att);
        k.pd.tilt_compensation = p[12] != 0.0;
    } else if (kind == 1) {
        k.kind = fl::Controller::Geometric;
        std::copy(p, p + 3, k.geometric.kp);
        std::copy(p + 3, p + 6, k.geometric.kd);
        std::copy(p + 6, p + 9, k.geometric.k_att);
        std::copy(p + 9, p + 12, k.geometric.k_rate);
        k.geometric.feedforward = p[12] != 0.0;
    } else {
        throw std::invalid_argument("flight: unknown controller kind");
    }
    return k;
}

fl::Controller flight_controller(int kind, In<1> g) {
    if (g.shape(0) != 13) throw std::invalid_argument("flight: the gain array must have 13 entries");
    return flight_controller_at(kind, g.data());
}

fl::Settings flight_settings(In<1> a) {
    if (a.shape(0) != 8) throw std::invalid_argument("flight: the settings array must have 8 entries");
    const double* p = a.data();
    fl::Settings st;
    st.t0 = p[0];
    st.period = p[1];
    st.substeps = static_cast<int>(p[2]);
    st.steps = static_cast<std::size_t>(p[3]);
    st.max_position_error = p[4];
    st.max_body_rate = p[5];
    st.has_ground = p[6] != 0.0;
    st.ground_height = p[7];
    if (st.substeps < 1 || !(st.period > 0.0)) throw std::invalid_argument("flight: invalid settings");
    return st;
}

fl::Reference flight_reference(int kind, In<2> rows, In<1> helix, In<1> breaks, In<3> coef, double yaw,
                               const fl::Settings& st) {
    fl::Reference ref;
    if (kind == 0) {
        if (rows.shape(0) != st.steps + 1 || rows.shape(1) != fl::kRef)
            throw std::invalid_argument("flight: the reference rows must have shape (steps + 1, 18)");
        ref.rows = rows.data();
    } else if (kind == 1) {
        if (helix.shape(0) != 4) throw std::invalid_argument("flight: the helix array must have 4 entries");
        ref.kind = fl::ReferenceKind::Helix;
        ref.helix.radius = helix.data()[0];
        ref.helix.height = helix.data()[1];
        ref.helix.duration = helix.data()[2];
        ref.helix.turns = helix.data()[3];
        ref.helix.init();
    } else if (kind == 2) {
        const std::size_t M = coef.shape(0);
        if (M < 1 || breaks.shape(0) != M + 1 || (coef.shape(2) != 3 && coef.shape(2) != 4))
            throw std::invalid_argument("flight: inconsistent polynomial reference shapes");
        ref.kind = fl::ReferenceKind::Polynomial;
        ref.polynomial = fl::Polynomial{breaks.data(), M, coef.data(), static_cast<int>(coef.shape(1)),
                                        static_cast<int>(coef.shape(2)), yaw};
    } else {
        throw std::invalid_argument("flight: unknown reference kind");
    }
    return ref;
}

// Memory blocks for the histories of single flights, recycled. A flight's arrays are freed when
// Python drops them; a fresh block for the next flight would be paid in page faults (1.2 MB for
// the 12 s helix at 500 Hz, up to 300 faults, measured at 0.1 to 0.8 ms a flight on a shared
// machine), so up to kKept blocks (kKeptBytes in all) are kept for reuse. A block starts with a
// 64-byte header holding its capacity. Never destroyed: arrays may outlive static destructors.
class HistoryBlocks {
public:
    static HistoryBlocks& instance() {
        static HistoryBlocks* blocks = new HistoryBlocks;
        return *blocks;
    }

    // A block of at least `bytes` (a kept one of at most twice that, else a new one).
    char* take(std::size_t bytes) {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            for (std::size_t i = 0; i < kept_.size(); ++i) {
                const std::size_t cap = capacity(kept_[i]);
                if (cap >= bytes && cap <= 2 * bytes) {
                    char* b = kept_[i];
                    kept_.erase(kept_.begin() + static_cast<std::ptrdiff_t>(i));
                    kept_bytes_ -= cap;
                    return b + kHeader;
                }
            }
        }
        char* b = static_cast<char*>(::operator new(bytes + kHeader, std::align_val_t(kHeader)));
        *reinterpret_cast<std::size_t*>(b) = bytes;
        return b + kHeader;
    }

    // Give back a block from take() (kept, or freed beyond the limits).
    void give(char* data) {
        char* b = data - kHeader;
        const std::size_t cap = capacity(b);
        {
            std::lock_guard<std::mutex> lock(mutex_);
            if (kept_.size() < kKept && kept_bytes_ + cap <= kKeptBytes) {
                kept_.push_back(b);
                kept_bytes_ += cap;
                return;
            }
        }
        ::operator delete(b, std::align_val_t(kHeader));
    }

private:
    static constexpr std::size_t kHeader = 64, kKept = 8, kKeptBytes = std::size_t(64) << 20;
    static std::size_t capacity(const char* b) { return *reinterpret_cast<const std::size_t*>(b); }

    std::mutex mutex_;
    std::vector<char*> kept_;
    std::size_t kept_bytes_ = 0;
};

// One flight with its histories: (status, steps, saturation count, state, command, wrench,
// forces, saturated, metrics (9,) = rms, max, max time per axis); the history arrays are sized
// for the full flight and written up to `steps` only (trim them to it: the rest of a recycled
// block holds an earlier flight's numbers).
nb::tuple fly(In<1> x0, In<1> vehicle, int controller, In<1> gains, In<1> settings, int ref_kind, In<2> rows, In<1> helix,
                 In<1> breaks, In<3> coef, double yaw) {
    if (x0.shape(0) != fl::kState) throw std::invalid_argument("fly: x0 must have 13 entries");
    const fl::Vehicle c = flight_vehicle(vehicle);
    const fl::Controller k = flight_controller(controller, gains);
    const fl::Settings st = flight_settings(settings);
    const fl::Reference ref = flight_reference(ref_kind, rows, helix, breaks, coef, yaw, st);
    const std::size_t n = st.steps;
    // the histories in one recycled block, owned by one capsule shared by the five arrays
    const std::size_t doubles = 13 * (n + 1) + 12 * n;
    char* block = HistoryBlocks::instance().take(sizeof(double) * doubles + n);
    nb::capsule owner(block, [](void* p) noexcept { HistoryBlocks::instance().give(static_cast<char*>(p)); });
    fl::Record rec;
    rec.state = reinterpret_cast<double*>(block);
    rec.command = rec.state + 13 * (n + 1);
    rec.wrench = rec.command + 4 * n;
    rec.forces = rec.wrench + 4 * n;
    rec.saturated = reinterpret_cast<bool*>(rec.forces + 4 * n);
    OutT<double, 2> state(rec.state, {n + 1, 13}, owner), command(rec.command, {n, 4}, owner),
        wrench(rec.wrench, {n, 4}, owner), forces(rec.forces, {n, 4}, owner);
    OutT<bool, 1> saturated(rec.saturated, {n}, owner);
    double* met;
    auto metrics = new_array_of<double, 1>({9}, met);
    fl::Outcome o;
    {
        nb::gil_scoped_release release;
        o = fl::fly(x0.data(), ref, c, k, st, rec);
    }
    std::copy(o.rms_error, o.rms_error + 3, met);
    std::copy(o.max_error, o.max_error + 3, met + 3);
    std::copy(o.max_error_time, o.max_error_time + 3, met + 6);
    return nb::make_tuple(o.status, o.steps, o.saturation_count, state, command, wrench, forces, saturated, metrics);
}

// N flights from the initial states X0 (N, 13) with one vehicle (1, 69) or one each (N, 69)
// and one set of gains (1, 13) or one each (N, 13), split over `threads`: (status (N,), steps (N,),
// saturation count (N,), final state (N, 13), metrics (N, 9) = rms, max, max time per axis,
// state (N, steps / stride + 1, 13) at every stride-th instant, or None); after a flight ends
// its state is held. `lanes` flights fly in lockstep (0: 4 with AVX, else 2), the results the
// same whatever it is.
nb::tuple fly_batch(In<2> X0, In<2> vehicles, int controller, In<2> gains, In<1> settings, int ref_kind, In<2> rows,
                       In<1> helix, In<1> breaks, In<3> coef, double yaw, bool histories, int threads,
                       std::size_t stride, int lanes) {
    // flights flown together: 4 with AVX (where the processor has it), else 2; 1 or 2 asked
    if (lanes == 0) lanes = fl::have_avx() ? 4 : 2;
    if (lanes != 1 && lanes != 2 && !(lanes == 4 && fl::have_avx()))
        throw std::invalid_argument("fly_batch: lanes must be 0, 1, 2 or 4 (4 with AVX)");
    if (X0.shape(1) != fl::kState) throw std::invalid_argument("fly_batch: X0 must have shape (N, 13)");
    if (vehicles.shape(1) != kVehicle || (vehicles.shape(0) != 1 && vehicles.shape(0) != X0.shape(0)))
        throw std::invalid_argument("fly_batch: vehicles must have shape (1, 69) or (N, 69)");
    if (gains.shape(1) != 13 || (gains.shape(0) != 1 && gains.shape(0) != X0.shape(0)))
        throw std::invalid_argument("fly_batch: gains must have shape (1, 13) or (N, 13)");
    std::vector<fl::Vehicle> cs;
    for (std::size_t i = 0; i < vehicles.shape(0); ++i) cs.push_back(flight_vehicle_at(vehicles.data() + kVehicle * i));
    std::vector<fl::Controller> ks;
    for (std::size_t i = 0; i < gains.shape(0); ++i) ks.push_back(flight_controller_at(controller, gains.data() + 13 * i));
    const fl::Settings st = flight_settings(settings);
    const fl::Reference ref = flight_reference(ref_kind, rows, helix, breaks, coef, yaw, st);
    const std::size_t N = X0.shape(0), n = st.steps;
    if (stride < 1 || stride > std::max<std::size_t>(n, 1)) throw std::invalid_argument("fly_batch: invalid stride");
    const std::size_t rows_kept = n / stride + 1;
    std::int64_t *status, *steps, *sat;
    double *fin, *met, *hist = nullptr;
    auto status_a = new_array_of<std::int64_t, 1>({N}, status);
    auto steps_a = new_array_of<std::int64_t, 1>({N}, steps);
    auto sat_a = new_array_of<std::int64_t, 1>({N}, sat);
    auto fin_a = new_array_of<double, 2>({N, 13}, fin);
    auto met_a = new_array_of<double, 2>({N, 9}, met);
    nb::object hist_o = nb::none();
    if (histories) hist_o = nb::cast(new_array_of<double, 3>({N, rows_kept, 13}, hist));
    const double* x = X0.data();
    {
        nb::gil_scoped_release release;
        auto record = [&](std::size_t b) {
            fl::Record rec;
            rec.stride = stride;
            if (hist) rec.state = hist + b * rows_kept * fl::kState;
            return rec;
        };
        auto store = [&](std::size_t b, const fl::Outcome& o, const fl::Record& rec) {
            if (hist)
                for (std::size_t j = o.steps / stride + 1; j < rows_kept; ++j)
                    std::copy(o.final_state, o.final_state + fl::kState, rec.state + j * fl::kState);
            status[b] = o.status;
            steps[b] = static_cast<std::int64_t>(o.steps);
            sat[b] = static_cast<std::int64_t>(o.saturation_count);
            std::copy(o.final_state, o.final_state + fl::kState, fin + b * fl::kState);
            std::copy(o.rms_error, o.rms_error + 3, met + 9 * b);
            std::copy(o.max_error, o.max_error + 3, met + 9 * b + 3);
            std::copy(o.max_error_time, o.max_error_time + 3, met + 9 * b + 6);
        };
        auto vehicle = [&](std::size_t b) -> const fl::Vehicle& { return cs[cs.size() == 1 ? 0 : b]; };
        auto gain = [&](std::size_t b) -> const fl::Controller& { return ks[ks.size() == 1 ? 0 : b]; };
        // flights in groups of `lanes` consecutive ones flown in lockstep (flight_lockstep.hpp);
        // the rest of a short last group in a pair and alone
        auto fly_group = [&](std::size_t a, std::size_t m) {
            const double* x0[4];
            const fl::Vehicle* c[4];
            const fl::Controller* k[4];
            fl::Record rec[4];
            fl::Outcome o[4];
            for (std::size_t j = 0; j < m; ++j) {
                x0[j] = x + (a + j) * fl::kState;
                c[j] = &vehicle(a + j);
                k[j] = &gain(a + j);
                rec[j] = record(a + j);
            }
            if (m == 4)
                fl::fly_quad_avx(x0, ref, c, k, st, rec, o);
            else if (m == 2)
                fl::fly_pair(x0, ref, c, k, st, rec, o);
            else
                o[0] = fl::fly(x0[0], ref, *c[0], *k[0], st, rec[0]);
            for (std::size_t j = 0; j < m; ++j) store(a + j, o[j], rec[j]);
        };
        const std::size_t L = static_cast<std::size_t>(lanes);
        for_each_flight((N + L - 1) / L, threads, [&](std::size_t g) {
            const std::size_t a = L * g, m = std::min(L, N - a);
            if (m != 3) {
                fly_group(a, m);
                return;
            }
            fly_group(a, 2);  // 3 left of a group of 4
            fly_group(a + 2, 1);
        });
    }
    return nb::make_tuple(status_a, steps_a, sat_a, fin_a, met_a, hist_o);
}

// The reference rows (n, 18) at the times t (n,), evaluated here (kind 1 or 2).
Out<2> flight_reference_rows(In<1> t, int ref_kind, In<1> helix, In<1> breaks, In<3> coef, double yaw) {
    fl::Settings st;
    In<2> none;
    const fl::Reference ref = flight_reference(ref_kind, none, helix, breaks, coef, yaw, st);
    if (ref.kind == fl::ReferenceKind::Sampled) throw std::invalid_argument("reference_rows: kind 1 or 2");
    const std::size_t n = t.shape(0);
    double* out;
    auto out_a = new_array<2>({n, static_cast<std::size_t>(fl::kRef)}, out);
    for (std::size_t i = 0; i < n; ++i) ref.row(i, t.data()[i], out + i * fl::kRef);
    return out_a;
}

// Derivative (13,) of the rigid-body model and one RK4 step, for the tests.
Out<1> flight_rhs(In<1> s, In<1> u, In<1> vehicle) {
    if (s.shape(0) != 13 || u.shape(0) != 4) throw std::invalid_argument("flight_rhs: shapes (13,), (4,)");
    const fl::Vehicle c = flight_vehicle(vehicle);
    double* out;
    auto out_a = new_array<1>({13}, out);
    fl::rhs(s.data(), u.data(), c, out);
    return out_a;
}

Out<1> flight_rk4(In<1> s, In<1> u, double h, int substeps, In<1> vehicle) {
    if (s.shape(0) != 13 || u.shape(0) != 4) throw std::invalid_argument("flight_rk4: shapes (13,), (4,)");
    const fl::Vehicle c = flight_vehicle(vehicle);
    double* out;
    auto out_a = new_array<1>({13}, out);
    std::copy(s.data(), s.data() + 13, out);
    for (int i = 0; i < substeps; ++i) fl::rk4_step(out, u.data(), h, c);
    return out_a;
}

// The dynamics of one control period for a controller written in Python: the vehicle(s)
// (V, 69), the RK4 step h and the substeps, held between calls.
class FlightModel {
public:
    FlightModel(In<2> vehicles, double h, int substeps) : h_(h), substeps_(substeps) {
        if (vehicles.shape(1) != kVehicle || vehicles.shape(0) < 1)
            throw std::invalid_argument("FlightModel: vehicles must have shape (V, 69)");
        if (substeps < 1 || !(h > 0.0)) throw std::invalid_argument("FlightModel: invalid step");
        for (std::size_t i = 0; i < vehicles.shape(0); ++i) cs_.push_back(flight_vehicle_at(vehicles.data() + kVehicle * i));
    }

    // One vehicle: state (13 floats) and command (4 floats), any sequences of numbers ->
    // (state list (13,), forces list (4,), wrench list (4,), saturated, status code 0 or 5).
    nb::tuple step(nb::handle state, nb::handle command) const {
        double s[fl::kState], cmd[4], next[fl::kState], f[4], w[4];
        read(state, s, fl::kState, "state");
        read(command, cmd, 4, "command");
        bool sat = false;
        const int code = fl::step(s, cmd, cs_[0], h_, substeps_, next, f, w, sat);
        return nb::make_tuple(list(next, fl::kState), list(f, 4), list(w, 4), sat, code);
    }

    // N vehicles: states (N, 13) and commands (N, 4) -> (states (N, 13), forces (N, 4),
    // wrench (N, 4), saturated (N,) uint8, status codes (N,) int64).
    nb::tuple step_batch(In<2> S, In<2> C) const {
        const std::size_t N = S.shape(0);
        if (S.shape(1) != fl::kState || C.shape(0) != N || C.shape(1) != 4 || (cs_.size() != 1 && cs_.size() != N))
            throw std::invalid_argument("FlightModel.step_batch: shapes (N, 13), (N, 4) and N or 1 vehicles");
        double *out, *f, *w;
        std::uint8_t* sat;
        std::int64_t* code;
        auto out_a = new_array<2>({N, static_cast<std::size_t>(fl::kState)}, out);
        auto f_a = new_array<2>({N, 4}, f);
        auto w_a = new_array<2>({N, 4}, w);
        auto sat_a = new_array_of<std::uint8_t, 1>({N}, sat);
        auto code_a = new_array_of<std::int64_t, 1>({N}, code);
        for (std::size_t b = 0; b < N; ++b) {
            bool sb = false;
            code[b] = fl::step(S.data() + fl::kState * b, C.data() + 4 * b, cs_[cs_.size() == 1 ? 0 : b], h_, substeps_,
                               out + fl::kState * b, f + 4 * b, w + 4 * b, sb);
            sat[b] = sb ? 1 : 0;
        }
        return nb::make_tuple(out_a, f_a, w_a, sat_a, code_a);
    }

private:
    static void read(nb::handle seq, double* out, Py_ssize_t n, const char* what) {
        PyObject* fast = PySequence_Fast(seq.ptr(), what);
        if (!fast) throw nb::python_error();
        const Py_ssize_t len = PySequence_Fast_GET_SIZE(fast);
        if (len != n) {
            Py_DECREF(fast);
            throw nb::type_error((std::string(what) + " must have " + std::to_string(n) + " entries; got " +
                                  std::to_string(len)).c_str());
        }
        PyObject** items = PySequence_Fast_ITEMS(fast);
        for (Py_ssize_t i = 0; i < n; ++i) {
            out[i] = PyFloat_AsDouble(items[i]);
            if (out[i] == -1.0 && PyErr_Occurred()) {
                Py_DECREF(fast);
                throw nb::python_error();
            }
        }
        Py_DECREF(fast);
    }

    static nb::list list(const double* v, int n) {
        nb::list l;
        for (int i = 0; i < n; ++i) l.append(v[i]);
        return l;
    }

    std::vector<fl::Vehicle> cs_;
    double h_;
    int substeps_;
};

// ==== end flight ==========================================================================

}  // namespace

void bind_flight(nb::module_& m) {
    m.def("fly", &fly, "x0"_a, "vehicle"_a, "controller"_a, "gains"_a, "settings"_a, "ref_kind"_a, "rows"_a, "helix"_a,
          "breaks"_a, "coefficients"_a, "yaw"_a, "One closed-loop flight of a built-in controller with its histories.");
    m.def("fly_batch", &fly_batch, "x0"_a, "vehicles"_a, "controller"_a, "gains"_a, "settings"_a, "ref_kind"_a, "rows"_a,
          "helix"_a, "breaks"_a, "coefficients"_a, "yaw"_a, "histories"_a = false, "threads"_a = 1, "stride"_a = 1, "lanes"_a = 0,
          "N closed-loop flights from the initial states x0 (N, 13), split over threads.");
    m.def("flight_reference_rows", &flight_reference_rows, "t"_a, "ref_kind"_a, "helix"_a, "breaks"_a,
          "coefficients"_a, "yaw"_a, "Reference rows (n, 18) at the times t evaluated in the core.");
    m.def("flight_rhs", &flight_rhs, "state"_a, "wrench"_a, "vehicle"_a, "The rigid-body model's derivative.");
    m.def("flight_rk4", &flight_rk4, "state"_a, "wrench"_a, "h"_a, "substeps"_a, "vehicle"_a,
          "RK4 steps of length h under a held wrench.");
    nb::class_<FlightModel>(m, "FlightModel", "The native dynamics of one control period (Python controllers).")
        .def(nb::init<In<2>, double, int>(), "vehicles"_a, "h"_a, "substeps"_a)
        .def("step", &FlightModel::step, "state"_a, "command"_a)
        .def("step_batch", &FlightModel::step_batch, "states"_a, "commands"_a);
}

}  // namespace quadtraj::bind
