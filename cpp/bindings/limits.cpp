// The limit functions of the compiled core: real roots on [0, 1] and the polynomial
// products behind thrust, tilt and body rate.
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

#include "quadtraj/limit_products.hpp"
#include "quadtraj/unit_roots.hpp"

#include "common.hpp"

namespace quadtraj::bind {
using namespace nb::literals;

namespace {

// ==== limits: real roots on [0, 1] ===========================================================
Out<2> unit_interval_roots(In<2> c, std::size_t width) {
    const std::size_t N = c.shape(0), n = c.shape(1);
    if (n == 0) throw std::invalid_argument("`c` needs at least one coefficient per row");
    const double* src = c.data();
    for (std::size_t i = 0; i < N * n; ++i)
        if (!std::isfinite(src[i])) throw std::invalid_argument("`c` holds a non-finite coefficient");
    double* data = nullptr;
    Out<2> out = new_array<2>({N, width}, data);
    std::fill(data, data + N * width, std::numeric_limits<double>::quiet_NaN());
    {
        nb::gil_scoped_release release;
        quadtraj::roots::UnitRoots roots;
        for (std::size_t i = 0; i < N; ++i) roots.solve(src + i * n, n - 1, data + i * width, width);
    }
    return out;
}
// Row-wise polynomial products of the limit checks (quadtraj/limit_products.hpp).
Out<2> poly_products(In<2> a, In<2> b) {
    const std::size_t M = a.shape(0), na = a.shape(1), nb = b.shape(1);
    if (b.shape(0) != M || na == 0 || nb == 0) throw std::invalid_argument("`a` and `b` need (M, n) shapes, n >= 1");
    double* data = nullptr;
    Out<2> out = new_array<2>({M, na + nb - 1}, data);
    const double *pa = a.data(), *pb = b.data();
    nb::gil_scoped_release release;
    for (std::size_t i = 0; i < M; ++i) quadtraj::limits::multiply(pa + i * na, na, pb + i * nb, nb, data + i * (na + nb - 1));
    return out;
}

Out<2> poly_dots(In<3> x, In<3> y) {
    const std::size_t M = x.shape(0), n = x.shape(1), m = y.shape(1), A = x.shape(2);
    if (y.shape(0) != M || y.shape(2) != A || n == 0 || m == 0)
        throw std::invalid_argument("`x` and `y` need (M, n, A) shapes, n >= 1");
    double* data = nullptr;
    Out<2> out = new_array<2>({M, n + m - 1}, data);
    const double *px = x.data(), *py = y.data();
    nb::gil_scoped_release release;
    for (std::size_t i = 0; i < M; ++i) quadtraj::limits::dot(px + i * n * A, n, py + i * m * A, m, A, data + i * (n + m - 1));
    return out;
}

Out<3> poly_crosses(In<3> x, In<3> y) {
    const std::size_t M = x.shape(0), n = x.shape(1), m = y.shape(1);
    if (y.shape(0) != M || x.shape(2) != 3 || y.shape(2) != 3 || n == 0 || m == 0)
        throw std::invalid_argument("`x` and `y` need (M, n, 3) shapes, n >= 1");
    double* data = nullptr;
    Out<3> out = new_array<3>({M, n + m - 1, 3}, data);
    const double *px = x.data(), *py = y.data();
    nb::gil_scoped_release release;
    for (std::size_t i = 0; i < M; ++i) quadtraj::limits::cross(px + i * n * 3, n, py + i * m * 3, m, data + i * (n + m - 1) * 3);
    return out;
}
Out<3> poly_values(In<3> c, In<2> s) {
    const std::size_t M = c.shape(0), n = c.shape(1), A = c.shape(2), C = s.shape(1);
    if (s.shape(0) != M || n == 0) throw std::invalid_argument("`c` (M, n, A) and `s` (M, C) need the same M, n >= 1");
    double* data = nullptr;
    Out<3> out = new_array<3>({M, C, A}, data);
    const double *pc = c.data(), *ps = s.data();
    nb::gil_scoped_release release;
    for (std::size_t i = 0; i < M; ++i) quadtraj::limits::values(pc + i * n * A, n, A, ps + i * C, C, data + i * C * A);
    return out;
}

// The derivatives 1, 2, 3 of the axes 0 .. A-1 (A = min(D, 3)) and derivative 1 of axis 3
// (the yaw, when D >= 4) in normalised time, from local-time coefficients (M, n, D).
nb::tuple piece_tables(In<3> coef, In<1> durations) {
    const std::size_t M = coef.shape(0), n = coef.shape(1), D = coef.shape(2);
    if (durations.shape(0) != M || n == 0 || D == 0)
        throw std::invalid_argument("`coef` (M, n, D) and `durations` (M,) need the same M");
    const std::size_t A = std::min<std::size_t>(D, 3);
    const double *pc = coef.data(), *pt = durations.data();
    nb::list out;
    for (std::size_t k = 1; k <= 3; ++k) {
        const std::size_t w = n > k ? n - k : 1;
        double* data = nullptr;
        Out<3> table = new_array<3>({M, w, A}, data);
        std::fill(data, data + M * w * A, 0.0);
        for (std::size_t i = 0; i < M; ++i)
            for (std::size_t d = 0; d < A; ++d)
                quadtraj::limits::scaled_derivative(pc + i * n * D, n, D, d, k, pt[i], data + i * w * A + d, A);
        out.append(table);
    }
    const std::size_t w = (D >= 4 && n > 1) ? n - 1 : 1;
    double* data = nullptr;
    Out<2> yaw = new_array<2>({M, w}, data);
    std::fill(data, data + M * w, 0.0);
    if (D >= 4)
        for (std::size_t i = 0; i < M; ++i) quadtraj::limits::scaled_derivative(pc + i * n * D, n, D, 3, 1, pt[i], data + i * w, 1);
    out.append(yaw);
    return nb::tuple(out);
}
// ==== end limits ==========================================================================

}  // namespace

void bind_limits(nb::module_& m) {
    m.def("unit_interval_roots", &unit_interval_roots, "c"_a, "width"_a,
          "Real roots in [0, 1] of the polynomials c (N, m + 1) (ascending) by Bernstein "
          "subdivision: (N, width), ascending, NaN-padded.");
    m.def("poly_products", &poly_products, "a"_a, "b"_a,
          "Row-wise products of polynomials a (M, na) and b (M, nb), ascending: (M, na + nb - 1).");
    m.def("poly_dots", &poly_dots, "x"_a, "y"_a,
          "Row-wise sums over the last axis of products of polynomial vectors x (M, n, A), y (M, m, A): (M, n + m - 1).");
    m.def("poly_crosses", &poly_crosses, "x"_a, "y"_a,
          "Row-wise cross products of polynomial 3-vectors x (M, n, 3), y (M, m, 3): (M, n + m - 1, 3).");
    m.def("poly_values", &poly_values, "c"_a, "s"_a,
          "Values (M, C, A) of the polynomial A-vectors c (M, n, A) at the points s (M, C) of each row.");
    m.def("piece_tables", &piece_tables, "coef"_a, "durations"_a,
          "Derivatives 1, 2, 3 of the axes 0..2 (M, n - k, 3) and the yaw rate (M, n - 1) in normalised time.");
}

}  // namespace quadtraj::bind
