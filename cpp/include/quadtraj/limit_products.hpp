// Arithmetic of many short polynomials, row by row (no Python here).
//
// The exact limit checks build, on every piece of a trajectory, polynomials such as the
// squared norm |t|^2 of the thrust vector or |t x j|^2 (t: thrust, j: jerk), from the
// pieces' derivative polynomials in normalised time, and evaluate them at candidate points.
// Each is a handful of products or Horner sums of polynomials of degree 3 to 30; done row by
// row here, an operation costs its multiply-adds and nothing else. Coefficients are
// ascending; a row of an (M, n, A) array holds n coefficients of A components, component
// fastest.
#pragma once

#include <cstddef>

namespace quadtraj::limits {

// out[0 .. na + nb - 2] = a * b (ascending coefficients).
inline void multiply(const double* a, std::size_t na, const double* b, std::size_t nb, double* out) {
    for (std::size_t k = 0; k + 1 < na + nb; ++k) out[k] = 0.0;
    for (std::size_t i = 0; i < na; ++i) {
        const double ai = a[i];
        for (std::size_t j = 0; j < nb; ++j) out[i + j] += ai * b[j];
    }
}

// out[0 .. n + m - 2] = sum_d x_d * y_d for polynomial A-vectors x (n coefficients) and y
// (m coefficients), stored coefficient-major: x[i * A + d].
inline void dot(const double* x, std::size_t n, const double* y, std::size_t m, std::size_t A, double* out) {
    for (std::size_t k = 0; k + 1 < n + m; ++k) out[k] = 0.0;
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < m; ++j) {
            double s = 0.0;
            for (std::size_t d = 0; d < A; ++d) s += x[i * A + d] * y[j * A + d];
            out[i + j] += s;
        }
}

// out[k * 3 + c] = (x cross y)_c, coefficient k, for polynomial 3-vectors as in dot.
inline void cross(const double* x, std::size_t n, const double* y, std::size_t m, double* out) {
    for (std::size_t k = 0; k + 1 < n + m; ++k) out[3 * k] = out[3 * k + 1] = out[3 * k + 2] = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        const double* a = x + 3 * i;
        for (std::size_t j = 0; j < m; ++j) {
            const double* b = y + 3 * j;
            double* o = out + 3 * (i + j);
            o[0] += a[1] * b[2] - a[2] * b[1];
            o[1] += a[2] * b[0] - a[0] * b[2];
            o[2] += a[0] * b[1] - a[1] * b[0];
        }
    }
}

// Values at the C points s[0 .. C) of a polynomial A-vector c (n coefficients, as in dot):
// out[p * A + d], by Horner's rule (at s = 1 the same additions as summing the coefficients
// from the top down).
inline void values(const double* c, std::size_t n, std::size_t A, const double* s, std::size_t C, double* out) {
    for (std::size_t p = 0; p < C; ++p) {
        const double x = s[p];
        double* o = out + p * A;
        for (std::size_t d = 0; d < A; ++d) o[d] = c[(n - 1) * A + d];
        for (std::size_t j = n - 1; j-- > 0;)
            for (std::size_t d = 0; d < A; ++d) o[d] = o[d] * x + c[j * A + d];
    }
}

// Derivative k (k >= 1) in normalised time s = tau / T of one piece's axis: from the
// ascending local-time coefficients a[i * D + axis] (i < n), out[j * stride] =
// a_(j+k) (j+1) ... (j+k) T^j for j < n - k (the falling factorial built up one factor at a
// time, as repeated differentiation does).
inline void scaled_derivative(const double* a, std::size_t n, std::size_t D, std::size_t axis, std::size_t k,
                              double T, double* out, std::size_t stride) {
    double power = 1.0;
    for (std::size_t j = 0; j + k < n; ++j) {
        double v = a[(j + k) * D + axis];
        for (std::size_t q = 1; q <= k; ++q) v *= static_cast<double>(j + q);
        out[j * stride] = v * power;
        power *= T;
    }
}

}  // namespace quadtraj::limits
