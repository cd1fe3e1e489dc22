// The planning functions of the compiled core: the minimum-derivative solve (batched and
// the one-problem fast path), evaluation, the duration gradient and time allocation.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <mutex>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "quadtraj/allocation.hpp"
#include "quadtraj/evaluate.hpp"
#include "quadtraj/finite.hpp"
#include "quadtraj/min_derivative.hpp"

#include "common.hpp"
#include "numpy_arrays.hpp"

namespace quadtraj::bind {
using namespace nb::literals;

namespace {

nb::tuple solve_min_derivative(int order, In<2> times, In<3> waypoints, Mask fixed, In<4> values,
                               int threads, int formulation) {
    const std::size_t B = waypoints.shape(0), n = waypoints.shape(1);
    const int D = static_cast<int>(waypoints.shape(2));
    const int m = order - 1, K = 2 * order;
    const std::size_t TB = times.shape(0), VB = values.shape(0);  // B, or 1: shared by all
    if (order < 1 || n < 2 || (TB != B && TB != 1) || times.shape(1) != n || fixed.shape(0) != n ||
        fixed.shape(1) != static_cast<std::size_t>(m) || (VB != B && VB != 1) || values.shape(1) != n ||
        values.shape(2) != static_cast<std::size_t>(m) || values.shape(3) != static_cast<std::size_t>(D))
        throw std::invalid_argument("solve_min_derivative: inconsistent array shapes");
    const std::size_t t_step = TB == 1 ? 0 : n, v_step = VB == 1 ? 0 : n * static_cast<std::size_t>(m * D);
    if (formulation < 0 || formulation > 2) throw std::invalid_argument("solve_min_derivative: formulation 0, 1 or 2");
    const auto how = static_cast<quadtraj::Formulation>(formulation);
    const std::size_t M = n - 1;
    double *coef, *cost, *res, *nodes;
    auto coef_a = new_array<4>({B, M, static_cast<std::size_t>(K), static_cast<std::size_t>(D)}, coef);
    auto cost_a = new_array<2>({B, static_cast<std::size_t>(D)}, cost);
    auto res_a = new_array<1>({B}, res);
    double* total;
    auto total_a = new_array<1>({B}, total);
    auto nodes_a = new_array<4>({B, n, static_cast<std::size_t>(order), static_cast<std::size_t>(D)}, nodes);
    const double* t = times.data();
    const double* w = waypoints.data();
    const std::uint8_t* f = fixed.data();
    const double* v = values.data();
    {
        nb::gil_scoped_release release;
        std::vector<quadtraj::MinDerivativeWorkspace> workspaces(thread_count(B, threads));
        // problems that share their times: one factorisation for all of them
        bool shared = B > 1 && how == quadtraj::Formulation::automatic;
        for (std::size_t b = 1; shared && TB > 1 && b < B; ++b) shared = std::equal(t, t + n, t + b * n);
        std::vector<char> done(B, 0);
        quadtraj::NodeWorkspace factor;
        const quadtraj::MinDerivativeInput common{order, n, D, t, nullptr, f, nullptr};
        if (shared && quadtraj::factor_shared_times(common, factor)) {
            for_each_problem(B, threads, [&](std::size_t b, std::size_t w_index) {
                quadtraj::MinDerivativeInput in{order, n, D, t, w + b * n * D, f, v + b * v_step};
                quadtraj::MinDerivativeOutput out{coef + b * M * K * D, cost + b * D, nodes + b * n * order * D, 0.0};
                done[b] = quadtraj::solve_with_factor(in, out, workspaces[w_index], factor);
                res[b] = out.residual;
            });
        }
        for_each_problem(B, threads, [&](std::size_t b, std::size_t w_index) {
            if (done[b]) return;
            quadtraj::MinDerivativeInput in{order, n, D, t + b * t_step, w + b * n * D, f, v + b * v_step};
            quadtraj::MinDerivativeOutput out{coef + b * M * K * D, cost + b * D, nodes + b * n * order * D, 0.0};
            try {
                quadtraj::solve_min_derivative(in, out, workspaces[w_index], how);
            } catch (const quadtraj::SingularSystem&) {
                throw quadtraj::SingularSystem("the optimality system of problem " + std::to_string(b) +
                                               " is singular in floating point (a zero pivot)");
            }
            res[b] = out.residual;
        });
        for (std::size_t b = 0; b < B; ++b) {  // summed as plan_one sums
            total[b] = 0.0;
            for (int d = 0; d < D; ++d) total[b] += cost[b * D + d];
        }
    }
    return nb::make_tuple(coef_a, cost_a, total_a, res_a, nodes_a);
}


// The fast path of quadtraj.plan for its common form: one problem, rest or free ends,
// no interior constraints. It accepts exactly what the validated path accepts (finite
// values, strictly increasing times, durations in [min_duration, max_duration], adjacent
// ratios up to max_ratio, n >= r so that the optimum is unique) and declines (false) for
// anything else, and for a solve that fails its checks (non-finite outputs, residual
// above `tolerance`, a singular system): the caller then takes the validated path, which
// names the problem. The arrays are read through NumPy's C API (cheaper than nanobind's
// import on a call this short): anything but aligned C-contiguous float64 arrays of 1 and
// 2 dimensions is declined.
struct FastLimits {
    double min_duration, max_duration, max_ratio, tolerance;
};
struct FastResult {  // the arrays read-only, sharing one block
    nb::object breaks, coefficients, cost_per_axis, node_derivatives;
    double cost = 0.0, residual = 0.0;
};

constexpr std::size_t kKeptWorkspaceBytes = std::size_t{32} << 20;  // about 80,000 segments in 3-D

bool solve_fast(int order, nb::handle times, nb::handle waypoints, bool start_free, bool end_free,
                const FastLimits& lim, FastResult& result) {
    const double* t = float64_data(times, 1);
    const double* w = float64_data(waypoints, 2);
    if (!t || !w) return false;
    const npy_intp* shape = PyArray_DIMS(reinterpret_cast<PyArrayObject*>(waypoints.ptr()));
    const std::size_t n = static_cast<std::size_t>(shape[0]);
    const int D = static_cast<int>(shape[1]);
    if (order < 1 || order > 8 || n < 2 || n < static_cast<std::size_t>(order) || D < 1 ||
        PyArray_DIMS(reinterpret_cast<PyArrayObject*>(times.ptr()))[0] != shape[0])
        return false;
    if (!quadtraj::all_finite(w, n * static_cast<std::size_t>(D))) return false;
    // a ratio well inside the limit passes by two products; within 4 ulps of it, the two
    // quotients decide exactly as the validated path does
    const double inside = lim.max_ratio * (1.0 - 4.0 * std::numeric_limits<double>::epsilon());
    double previous = 0.0;
    for (std::size_t i = 0; i + 1 < n; ++i) {
        const double d = t[i + 1] - t[i];  // NaN and inf fail these comparisons
        if (!(d >= lim.min_duration && d <= lim.max_duration) || !std::isfinite(t[i]) || !std::isfinite(t[i + 1]))
            return false;
        if (i > 0 && !(d <= inside * previous && previous <= inside * d) &&
            !(std::max(d / previous, previous / d) <= lim.max_ratio))
            return false;
        previous = d;
    }
    const std::size_t M = n - 1, K = 2 * static_cast<std::size_t>(order);
    const std::size_t Du = static_cast<std::size_t>(D), r = static_cast<std::size_t>(order);
    const std::size_t at_coef = n, at_cost = at_coef + M * K * Du, at_nodes = at_cost + Du;
    const Block block(at_nodes + n * r * Du);  // the four result arrays in one allocation
    double* breaks = block.data();
    double* coef = breaks + at_coef;
    double* cost = breaks + at_cost;
    double* nodes = breaks + at_nodes;
    std::copy(t, t + n, breaks);
    // the solve reads the checked copy of the times (the caller's array may change while the
    // GIL is released)
    quadtraj::MinDerivativeInput in{order, n, D, breaks, w, nullptr, nullptr, !start_free, !end_free};
    quadtraj::MinDerivativeOutput out{coef, cost, nodes, 0.0};
    {
        std::optional<nb::gil_scoped_release> release;  // not for small problems: it costs more than their solve
        if (n * Du > 256) release.emplace();
        // This thread's buffers are reused from call to call: freeing and allocating them
        // afresh costs a page fault per 4 KiB touched (about 2 us each on a virtual machine,
        // more than the solve). Buffers grown beyond kKeptWorkspaceBytes are released.
        thread_local quadtraj::MinDerivativeWorkspace kept;
        try {
            quadtraj::solve_min_derivative(in, out, kept);
        } catch (const quadtraj::SingularSystem&) {
            out.residual = std::numeric_limits<double>::quiet_NaN();
        }
        if (kept.bytes() > kKeptWorkspaceBytes) kept = quadtraj::MinDerivativeWorkspace{};
    }
    if (!(out.residual <= lim.tolerance)) return false;
    // coefficients, cost and node derivatives lie in one block, back to back
    if (!quadtraj::all_finite(coef, at_nodes + n * r * Du - at_coef)) return false;
    result.cost = 0.0;
    for (int d = 0; d < D; ++d) result.cost += cost[d];
    result.residual = out.residual;
    result.breaks = block.frozen(0, {n});
    result.coefficients = block.frozen(at_coef, {M, K, Du});
    result.cost_per_axis = block.frozen(at_cost, {Du});
    result.node_derivatives = block.frozen(at_nodes, {n, r, Du});
    return true;
}

// (breaks, coefficients, cost per axis, the cost, residual, node derivatives), or None
// where solve_fast declines.
nb::object plan_one(int order, nb::handle times, nb::handle waypoints, bool start_free, bool end_free,
                    double min_duration, double max_duration, double max_ratio, double tolerance) {
    FastResult f;
    if (!solve_fast(order, times, waypoints, start_free, end_free,
                    FastLimits{min_duration, max_duration, max_ratio, tolerance}, f))
        return nb::none();
    return nb::make_tuple(f.breaks, f.coefficients, f.cost_per_axis, f.cost, f.residual, f.node_derivatives);
}

// ---- plan's results made here -------------------------------------------------------
// A paper-size plan solves in well under a microsecond; making its PiecewisePolynomial
// and PlanResult in Python took longer than the solve. plan_result makes them here: the
// instances made by their classes' own __new__, the trajectory's slots set through their
// member descriptors (as PiecewisePolynomial.construct_fast does), the result's fields
// written into its __dict__ (a frozen dataclass's __init__ sets them one by one). The classes and limits are registered once by
// quadtraj.planning.plan (register_plan_result); the objects are kept for the life of the
// process (never released: they outlive the module's teardown).
struct PlanTypes {
    PyObject* trajectory = nullptr;  // PiecewisePolynomial
    PyObject* result = nullptr;      // PlanResult
    PyObject* slots[5] = {};         // _breaks, _coefficients, _outside, _dcache, _durations
    PyObject* fields[6] = {};        // trajectory, order, cost, cost_per_axis, residual, node_derivatives
    PyObject* order_names = nullptr;  // {"jerk": 3, ...}
    PyObject* outside = nullptr;      // "raise"
    PyObject* empty = nullptr;        // ()
    double min_duration = 0.0, max_duration = 0.0, tolerance = 0.0, max_ratio[9] = {};
    std::size_t max_size = 0;
};
PlanTypes plan_types;

void register_plan_result(nb::handle trajectory_type, nb::handle result_type, nb::dict order_names,
                          double min_duration, double max_duration, std::vector<double> max_ratio, double tolerance,
                          std::size_t max_size) {
    if (!PyType_Check(trajectory_type.ptr()) || !PyType_Check(result_type.ptr()) || max_ratio.size() != 8)
        throw std::invalid_argument("register_plan_result: two classes and 8 ratio limits");
    PlanTypes t;
    t.trajectory = trajectory_type.inc_ref().ptr();
    t.result = result_type.inc_ref().ptr();
    const char* slot_names[5] = {"_breaks", "_coefficients", "_outside", "_dcache", "_durations"};
    for (int i = 0; i < 5; ++i) {
        nb::object d = trajectory_type.attr(slot_names[i]);
        if (!PyObject_TypeCheck(d.ptr(), &PyMemberDescr_Type))
            throw std::invalid_argument(std::string("register_plan_result: not a slot: ") + slot_names[i]);
        t.slots[i] = d.release().ptr();
    }
    const char* field_names[6] = {"trajectory", "order", "cost", "cost_per_axis", "residual", "node_derivatives"};
    for (int i = 0; i < 6; ++i)
        if (!(t.fields[i] = PyUnicode_InternFromString(field_names[i]))) throw nb::python_error();
    t.order_names = order_names.inc_ref().ptr();
    if (!(t.outside = PyUnicode_InternFromString("raise")) || !(t.empty = PyTuple_New(0))) throw nb::python_error();
    t.min_duration = min_duration;
    t.max_duration = max_duration;
    t.tolerance = tolerance;
    for (int r = 1; r <= 8; ++r) t.max_ratio[r] = max_ratio[static_cast<std::size_t>(r - 1)];
    t.max_size = max_size;
    plan_types = t;
}

// cls.__new__(cls), as object.__new__ does for a class without its own
nb::object new_instance(PyObject* cls) {
    auto* type = reinterpret_cast<PyTypeObject*>(cls);
    PyObject* obj = type->tp_new(type, plan_types.empty, nullptr);
    if (!obj) throw nb::python_error();
    return nb::steal(obj);
}
void set_slot(PyObject* descriptor, nb::handle obj, PyObject* value) {
    if (Py_TYPE(descriptor)->tp_descr_set(descriptor, obj.ptr(), value) < 0) throw nb::python_error();
}

// order as plan takes it (an int 1 .. 8 or a name), or 0 for anything else
int fast_order(nb::handle order) {
    if (PyLong_CheckExact(order.ptr())) {
        const long r = PyLong_AsLong(order.ptr());
        if (r == -1 && PyErr_Occurred()) {
            PyErr_Clear();
            return 0;
        }
        return r >= 1 && r <= 8 ? static_cast<int>(r) : 0;
    }
    if (!PyUnicode_CheckExact(order.ptr())) return 0;
    PyObject* r = PyDict_GetItemWithError(plan_types.order_names, order.ptr());  // borrowed
    if (!r) {
        PyErr_Clear();
        return 0;
    }
    if (!PyLong_CheckExact(r)) return 0;
    const long value = PyLong_AsLong(r);
    if (value == -1 && PyErr_Occurred()) {
        PyErr_Clear();
        return 0;
    }
    return value >= 1 && value <= 8 ? static_cast<int>(value) : 0;
}
// 0 rest, 1 free, -1 anything else
int fast_end(nb::handle end) {
    if (!PyUnicode_CheckExact(end.ptr())) return -1;
    if (PyUnicode_CompareWithASCIIString(end.ptr(), "rest") == 0) return 0;
    if (PyUnicode_CompareWithASCIIString(end.ptr(), "free") == 0) return 1;
    return -1;
}

// plan(waypoints, times, order, start=start, end=end) of its common form as a finished
// PlanResult, or None: then the validated path solves it or names the problem. The
// arguments are plan's own, unconverted; only exact ndarrays are taken.
nb::object plan_result(nb::handle order, nb::handle times, nb::handle waypoints, nb::handle start, nb::handle end) {
    const PlanTypes& pt = plan_types;
    if (!pt.result) throw std::runtime_error("plan_result: register_plan_result was not called");
    const int r = fast_order(order), s = fast_end(start), e = fast_end(end);
    if (r == 0 || s < 0 || e < 0 || !PyArray_CheckExact(times.ptr()) || !PyArray_CheckExact(waypoints.ptr()) ||
        static_cast<std::size_t>(PyArray_SIZE(reinterpret_cast<PyArrayObject*>(waypoints.ptr()))) > pt.max_size)
        return nb::none();
    FastResult f;
    if (!solve_fast(r, times, waypoints, s == 1, e == 1,
                    FastLimits{pt.min_duration, pt.max_duration, pt.max_ratio[r], pt.tolerance}, f))
        return nb::none();
    nb::object trajectory = new_instance(pt.trajectory);
    nb::object dcache = nb::steal(PyDict_New());
    if (!dcache.is_valid()) throw nb::python_error();
    set_slot(pt.slots[0], trajectory, f.breaks.ptr());
    set_slot(pt.slots[1], trajectory, f.coefficients.ptr());
    set_slot(pt.slots[2], trajectory, pt.outside);
    set_slot(pt.slots[3], trajectory, dcache.ptr());
    set_slot(pt.slots[4], trajectory, Py_None);
    nb::object result = new_instance(pt.result);
    nb::object fields = nb::steal(PyObject_GenericGetDict(result.ptr(), nullptr));
    if (!fields.is_valid()) throw nb::python_error();
    nb::object values[6] = {trajectory, nb::int_(r), nb::float_(f.cost), f.cost_per_axis, nb::float_(f.residual),
                            f.node_derivatives};
    for (int i = 0; i < 6; ++i)
        if (PyDict_SetItem(fields.ptr(), pt.fields[i], values[i].ptr()) < 0) throw nb::python_error();
    return result;
}

// (values (N, D), index of the first time outside the range, of the first time that is
// not finite, of the first sample with a non-finite value; -1 for none)
nb::tuple evaluate(In<1> breaks, In<3> coef, In<1> t, int derivative, bool hold) {
    const std::size_t M = coef.shape(0), N = t.shape(0);
    const int K = static_cast<int>(coef.shape(1)), D = static_cast<int>(coef.shape(2));
    if (breaks.shape(0) != M + 1 || M < 1 || derivative < 0 || K > 64)
        throw std::invalid_argument("evaluate: inconsistent array shapes");
    double* out;
    auto out_a = new_array<2>({N, static_cast<std::size_t>(D)}, out);
    quadtraj::EvaluationFlags flags;
    {
        nb::gil_scoped_release release;
        flags = quadtraj::evaluate_piecewise(breaks.data(), M, coef.data(), K, D, t.data(), N, derivative, hold, out);
    }
    return nb::make_tuple(out_a, static_cast<long long>(flags.first_outside),
                          static_cast<long long>(flags.first_bad_time),
                          static_cast<long long>(flags.first_nonfinite));
}

Out<1> duration_gradient(In<1> durations, In<3> coef, In<2> table) {
    const std::size_t M = coef.shape(0);
    const int K = static_cast<int>(coef.shape(1)), D = static_cast<int>(coef.shape(2));
    if (durations.shape(0) != M || K % 2 != 0 || table.shape(0) != static_cast<std::size_t>(K) ||
        table.shape(1) != static_cast<std::size_t>(K))
        throw std::invalid_argument("duration_gradient: inconsistent array shapes");
    double* out;
    auto out_a = new_array<1>({M}, out);
    {
        nb::gil_scoped_release release;
        quadtraj::duration_gradient(durations.data(), M, coef.data(), K / 2, D, table.data(), out);
    }
    return out_a;
}


// ==== time allocation ===================================================================
// One allocation (allocation.hpp) of a problem validated in Python: waypoints (n, D),
// fixed (n, r-1) uint8, values (n, r-1, D), table (2r, 2r) of duration_gradient, bounds
// lo, hi and the start t0 (M,); kind 0 none, 1 equal, 2 upper. Returns (durations (M,),
// stop code, iterations, evaluations, Hessians, KKT residual).
nb::tuple allocate_durations(int order, In<2> waypoints, Mask fixed, In<3> values, In<2> table, double start_time,
                             double weight, In<1> lo, In<1> hi, In<1> t0, int kind, double total, double ratio_limit,
                             double solve_tolerance, double target, int max_iterations, int band) {
    const std::size_t n = waypoints.shape(0), M = n - 1;
    const int D = static_cast<int>(waypoints.shape(1)), m = order - 1;
    if (order < 1 || order > 8 || n < 2 || fixed.shape(0) != n || fixed.shape(1) != static_cast<std::size_t>(m) ||
        values.shape(0) != n || values.shape(1) != static_cast<std::size_t>(m) ||
        values.shape(2) != static_cast<std::size_t>(D) || table.shape(0) != static_cast<std::size_t>(2 * order) ||
        table.shape(1) != static_cast<std::size_t>(2 * order) || lo.shape(0) != M || hi.shape(0) != M ||
        t0.shape(0) != M || kind < 0 || kind > 2 || max_iterations < 0 || band < 1)
        throw std::invalid_argument("allocate_durations: inconsistent arguments");
    quadtraj::AllocationProblem p;
    p.solve = quadtraj::MinDerivativeInput{order, n, D, nullptr, waypoints.data(), fixed.data(), values.data()};
    p.table = table.data();
    p.start_time = start_time;
    p.weight = weight;
    p.segments = M;
    p.lo = lo.data();
    p.hi = hi.data();
    p.kind = static_cast<quadtraj::TotalKind>(kind);
    p.total = total;
    p.ratio_limit = ratio_limit;
    p.solve_tolerance = solve_tolerance;
    p.target = target;
    p.max_iterations = max_iterations;
    p.band = band;
    double* t;
    auto t_a = new_array<1>({M}, t);
    std::copy(t0.data(), t0.data() + M, t);
    quadtraj::AllocationOutcome out;
    {
        nb::gil_scoped_release release;
        out = quadtraj::allocate_durations(p, t);
    }
    return nb::make_tuple(t_a, static_cast<int>(out.stop), out.iterations, out.evaluations, out.hessians,
                          out.residual);
}

// clip(a shape, lo, hi) with the common factor a that makes the sum `total`.
Out<1> fit_total(In<1> shape, In<1> lo, In<1> hi, double total) {
    const std::size_t M = shape.shape(0);
    if (lo.shape(0) != M || hi.shape(0) != M) throw std::invalid_argument("fit_total: inconsistent array shapes");
    double* x;
    auto x_a = new_array<1>({M}, x);
    std::copy(shape.data(), shape.data() + M, x);
    quadtraj::alloc::fit_total(x, lo.data(), hi.data(), M, total);
    return x_a;
}
// ==== end time allocation ===============================================================

}  // namespace

void bind_planning(nb::module_& m) {
    m.def("solve_min_derivative", &solve_min_derivative, "order"_a, "times"_a, "waypoints"_a, "fixed"_a,
          "values"_a, "threads"_a = 1, "formulation"_a = 0,
          "Solve B minimum-derivative problems: times (B, n) or (1, n) shared, waypoints (B, n, D), "
          "fixed (n, r-1) uint8, values (B, n, r-1, D) or (1, n, r-1, D) shared; formulation 0 chooses, 1 the node system, 2 the "
          "continuity system. Returns coefficients (B, M, 2r, D), cost (B, D), "
          "residual (B,), node derivatives (B, n, r, D).");
    m.def("plan_one", &plan_one, "order"_a, "times"_a, "waypoints"_a, "start_free"_a, "end_free"_a,
          "min_duration"_a, "max_duration"_a, "max_ratio"_a, "tolerance"_a,
          "The fast path of one rest/free-ended problem: None when it declines.");
    m.def(
        "set_wide_nodes",
        [](bool on) { return quadtraj::detail::set_wide_nodes(on); },
        "on"_a,
        "Whether the node system may take 3-4 axes per AVX vector (where the processor has AVX2); "
        "returns the previous setting. For tests and benchmarks: both give the same bits.");
    m.def("register_plan_result", &register_plan_result, "trajectory_type"_a, "result_type"_a, "order_names"_a,
          "min_duration"_a, "max_duration"_a, "max_ratio"_a, "tolerance"_a, "max_size"_a,
          "The classes and limits of plan_result (once, at import).");
    m.def("plan_result", &plan_result, "order"_a.none(), "times"_a.none(), "waypoints"_a.none(), "start"_a.none(),
          "end"_a.none(),
          "plan's common form as a finished PlanResult, or None when it declines.");
    m.def("evaluate", &evaluate, "breaks"_a, "coefficients"_a, "t"_a, "derivative"_a = 0, "hold"_a = false,
          "Values (N, D) of derivative k at the times t (N,) of a piecewise polynomial.");
    m.def("duration_gradient", &duration_gradient, "durations"_a, "coefficients"_a, "table"_a,
          "dE/dT (M,) of the optimal cost at fixed node derivatives.");
    m.def("allocate_durations", &allocate_durations, "order"_a, "waypoints"_a, "fixed"_a, "values"_a, "table"_a,
          "start_time"_a, "weight"_a, "lo"_a, "hi"_a, "t0"_a, "kind"_a, "total"_a, "ratio_limit"_a,
          "solve_tolerance"_a, "target"_a, "max_iterations"_a, "band"_a,
          "Optimal segment durations by projected Newton steps (GIL released).");
    m.def("fit_total", &fit_total, "shape"_a, "lo"_a, "hi"_a, "total"_a,
          "clip(a shape, lo, hi) with the factor a that makes the sum `total`.");
}

}  // namespace quadtraj::bind
