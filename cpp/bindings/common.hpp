// What the binding files share: the array types of the boundary (C-contiguous float64 in,
// new NumPy arrays out), their allocation, and the loops that split a batch over threads.
#pragma once

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <initializer_list>
#include <thread>
#include <type_traits>
#include <vector>

namespace quadtraj::bind {

namespace nb = nanobind;

template <std::size_t N>
using In = nb::ndarray<const double, nb::ndim<N>, nb::c_contig, nb::device::cpu>;
using Mask = nb::ndarray<const std::uint8_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

template <std::size_t N>
using Out = nb::ndarray<nb::numpy, double, nb::ndim<N>>;

// A new NumPy array of `shape` owning `data` (allocated here, filled by the caller).
template <class Array>
Array make_array(std::initializer_list<std::size_t> shape, double*& data) {
    std::size_t size = 1;
    for (auto s : shape) size *= s;
    data = new double[std::max<std::size_t>(size, 1)];
    nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<double*>(p); });
    return Array(data, shape, owner);
}

template <std::size_t N>
Out<N> new_array(std::initializer_list<std::size_t> shape, double*& data) {
    return make_array<Out<N>>(shape, data);
}

// Run body(b, w) for b in [0, B) on up to `threads` threads (w: the thread's index, below
// thread_count(B, threads)); rethrows the first failure.
inline std::size_t thread_count(std::size_t B, int threads) {
    return std::max<std::size_t>(1, std::min<std::size_t>(B, static_cast<std::size_t>(std::max(threads, 1))));
}

// body(b, w), or body(b) for a body that needs no per-thread state
template <class Body>
void run_one(Body& body, std::size_t b, std::size_t w) {
    if constexpr (std::is_invocable_v<Body&, std::size_t, std::size_t>)
        body(b, w);
    else
        body(b);
}

template <class Body>
void for_each_problem(std::size_t B, int threads, Body&& body) {
    const std::size_t T = thread_count(B, threads);
    if (T == 1) {
        for (std::size_t b = 0; b < B; ++b) run_one(body, b, 0);
        return;
    }
    std::vector<std::exception_ptr> errors(T);
    std::vector<std::thread> pool;
    for (std::size_t w = 0; w < T; ++w) {
        pool.emplace_back([&, w] {
            try {
                for (std::size_t b = w * B / T; b < (w + 1) * B / T; ++b) run_one(body, b, w);
            } catch (...) {
                errors[w] = std::current_exception();
            }
        });
    }
    for (auto& t : pool) t.join();
    for (auto& e : errors)
        if (e) std::rethrow_exception(e);
}

template <class T, std::size_t N>
using OutT = nb::ndarray<nb::numpy, T, nb::ndim<N>>;

template <class T, std::size_t N>
OutT<T, N> new_array_of(std::initializer_list<std::size_t> shape, T*& data) {
    std::size_t size = 1;
    for (auto s : shape) size *= s;
    const std::size_t n = std::max<std::size_t>(size, 1);
    data = new T[n]();
    nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<T*>(p); });
    return OutT<T, N>(data, shape, owner);
}

void bind_planning(nb::module_& m);
void bind_flight(nb::module_& m);
void bind_limits(nb::module_& m);

}  // namespace quadtraj::bind
