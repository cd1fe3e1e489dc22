// The Python binding of the compiled core: validated, C-contiguous float64 arrays in,
// new arrays out. Validation and messages stay in Python (quadtraj.planning); failures
// here raise quadtraj.NumericalError.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/tuple.h>

#include <algorithm>
#include <cstdint>
#include <exception>
#include <string>
#include <thread>
#include <vector>

#include "quadtraj/evaluate.hpp"
#include "quadtraj/min_derivative.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

template <std::size_t N>
using In = nb::ndarray<const double, nb::ndim<N>, nb::c_contig, nb::device::cpu>;
using Mask = nb::ndarray<const std::uint8_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

template <std::size_t N>
using Out = nb::ndarray<nb::numpy, double, nb::ndim<N>>;

template <std::size_t N>
Out<N> new_array(std::initializer_list<std::size_t> shape, double*& data) {
    std::size_t size = 1;
    for (auto s : shape) size *= s;
    data = new double[std::max<std::size_t>(size, 1)];
    nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<double*>(p); });
    return Out<N>(data, shape, owner);
}

// Run body(b) for b in [0, B) on up to `threads` threads; rethrows the first failure.
template <class Body>
void for_each_problem(std::size_t B, int threads, Body&& body) {
    const std::size_t T = std::max<std::size_t>(1, std::min<std::size_t>(B, static_cast<std::size_t>(std::max(threads, 1))));
    if (T == 1) {
        for (std::size_t b = 0; b < B; ++b) body(b);
        return;
    }
    std::vector<std::exception_ptr> errors(T);
    std::vector<std::thread> pool;
    for (std::size_t w = 0; w < T; ++w) {
        pool.emplace_back([&, w] {
            try {
                for (std::size_t b = w * B / T; b < (w + 1) * B / T; ++b) body(b);
            } catch (...) {
                errors[w] = std::current_exception();
            }
        });
    }
    for (auto& t : pool) t.join();
    for (auto& e : errors)
        if (e) std::rethrow_exception(e);
}

nb::tuple solve_min_derivative(int order, In<2> times, In<3> waypoints, Mask fixed, In<4> values,
                               int threads) {
    const std::size_t B = waypoints.shape(0), n = waypoints.shape(1);
    const int D = static_cast<int>(waypoints.shape(2));
    const int m = order - 1, K = 2 * order;
    if (order < 1 || n < 2 || times.shape(0) != B || times.shape(1) != n || fixed.shape(0) != n ||
        fixed.shape(1) != static_cast<std::size_t>(m) || values.shape(0) != B || values.shape(1) != n ||
        values.shape(2) != static_cast<std::size_t>(m) || values.shape(3) != static_cast<std::size_t>(D))
        throw std::invalid_argument("solve_min_derivative: inconsistent array shapes");
    const std::size_t M = n - 1;
    double *coef, *cost, *res, *nodes;
    auto coef_a = new_array<4>({B, M, static_cast<std::size_t>(K), static_cast<std::size_t>(D)}, coef);
    auto cost_a = new_array<2>({B, static_cast<std::size_t>(D)}, cost);
    auto res_a = new_array<1>({B}, res);
    auto nodes_a = new_array<4>({B, n, static_cast<std::size_t>(order), static_cast<std::size_t>(D)}, nodes);
    const double* t = times.data();
    const double* w = waypoints.data();
    const std::uint8_t* f = fixed.data();
    const double* v = values.data();
    {
        nb::gil_scoped_release release;
        for_each_problem(B, threads, [&](std::size_t b) {
            quadtraj::MinDerivativeInput in{order, n, D, t + b * n, w + b * n * D, f, v + b * n * m * D};
            quadtraj::MinDerivativeOutput out{coef + b * M * K * D, cost + b * D, nodes + b * n * order * D, 0.0};
            try {
                quadtraj::solve_min_derivative(in, out);
            } catch (const quadtraj::SingularSystem&) {
                throw quadtraj::SingularSystem("the optimality system of problem " + std::to_string(b) +
                                               " is singular in floating point (a zero pivot)");
            }
            res[b] = out.residual;
        });
    }
    return nb::make_tuple(coef_a, cost_a, res_a, nodes_a);
}

Out<2> evaluate(In<1> breaks, In<3> coef, In<1> t, int derivative, bool hold) {
    const std::size_t M = coef.shape(0), N = t.shape(0);
    const int K = static_cast<int>(coef.shape(1)), D = static_cast<int>(coef.shape(2));
    if (breaks.shape(0) != M + 1 || M < 1 || derivative < 0)
        throw std::invalid_argument("evaluate: inconsistent array shapes");
    double* out;
    auto out_a = new_array<2>({N, static_cast<std::size_t>(D)}, out);
    {
        nb::gil_scoped_release release;
        quadtraj::evaluate_piecewise(breaks.data(), M, coef.data(), K, D, t.data(), N, derivative, hold, out);
    }
    return out_a;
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

}  // namespace

NB_MODULE(_core, m) {
    m.doc() = "The compiled core of quadtraj (an implementation detail; use the quadtraj API).";
    static PyObject* numerical_error = [] {
        nb::object cls = nb::module_::import_("quadtraj.errors").attr("NumericalError");
        return cls.release().ptr();
    }();
    nb::register_exception_translator(
        [](const std::exception_ptr& p, void*) {
            try {
                std::rethrow_exception(p);
            } catch (const quadtraj::SingularSystem& e) {
                PyErr_SetString(numerical_error, e.what());
            }
        });
    m.def("solve_min_derivative", &solve_min_derivative, "order"_a, "times"_a, "waypoints"_a, "fixed"_a,
          "values"_a, "threads"_a = 1,
          "Solve B minimum-derivative problems: times (B, n), waypoints (B, n, D), fixed (n, r-1) "
          "uint8, values (B, n, r-1, D). Returns coefficients (B, M, 2r, D), cost (B, D), "
          "residual (B,), node derivatives (B, n, r, D).");
    m.def("evaluate", &evaluate, "breaks"_a, "coefficients"_a, "t"_a, "derivative"_a = 0, "hold"_a = false,
          "Values (N, D) of derivative k at the times t (N,) of a piecewise polynomial.");
    m.def("duration_gradient", &duration_gradient, "durations"_a, "coefficients"_a, "table"_a,
          "dE/dT (M,) of the optimal cost at fixed node derivatives.");
}
