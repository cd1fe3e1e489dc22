// NumPy arrays read and made through NumPy's C API, for the one call where taking its
// arrays and making its results is most of the call (plan_one: a paper-size plan is about
// 10 us). nanobind's export goes through the buffer protocol and costs about 3,000
// instructions an array, its import about 1,000; the C API costs a few hundred.
//
// Several arrays share one allocation (a Block), owned by a capsule that each array holds
// as its base: the memory lives while any of them does.
#pragma once

#include <nanobind/nanobind.h>

#include <cstddef>
#include <initializer_list>
#include <new>

// the module (module.cpp) imports NumPy's C API once; the other files use its table
#define PY_ARRAY_UNIQUE_SYMBOL quadtraj_core_ARRAY_API
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#ifndef QUADTRAJ_IMPORT_NUMPY
#define NO_IMPORT_ARRAY
#endif
#include <numpy/arrayobject.h>

namespace quadtraj::bind {

namespace nb = nanobind;

// The data of `object` when it is an aligned C-contiguous float64 NumPy array of `ndim`
// dimensions (read only), else nullptr.
inline const double* float64_data(nb::handle object, int ndim) {
    if (!PyArray_Check(object.ptr())) return nullptr;
    auto* a = reinterpret_cast<PyArrayObject*>(object.ptr());
    if (PyArray_NDIM(a) != ndim || PyArray_TYPE(a) != NPY_DOUBLE || !PyArray_ISCARRAY_RO(a) ||
        PyArray_ISBYTESWAPPED(a))
        return nullptr;
    return static_cast<const double*>(PyArray_DATA(a));
}

// `size` doubles in one allocation, owned by a capsule.
class Block {
public:
    explicit Block(std::size_t size)
        : data_(new double[size > 0 ? size : 1]),
          owner_(data_, [](void* p) noexcept { delete[] static_cast<double*>(p); }) {}
    double* data() const { return data_; }

    // A read-only C-contiguous float64 array of `shape` over data() + offset.
    nb::object frozen(std::size_t offset, std::initializer_list<std::size_t> shape) const {
        npy_intp dims[NPY_MAXDIMS];
        int nd = 0;
        for (std::size_t s : shape) dims[nd++] = static_cast<npy_intp>(s);
        PyObject* a = PyArray_New(&PyArray_Type, nd, dims, NPY_DOUBLE, nullptr, data_ + offset, 0,
                                  NPY_ARRAY_C_CONTIGUOUS | NPY_ARRAY_ALIGNED, nullptr);
        if (!a) throw nb::python_error();
        nb::object array = nb::steal(a);
        if (PyArray_SetBaseObject(reinterpret_cast<PyArrayObject*>(a), owner_.inc_ref().ptr()) < 0)
            throw nb::python_error();  // SetBaseObject took the reference even on failure
        return array;
    }

private:
    double* data_;
    nb::capsule owner_;
};

}  // namespace quadtraj::bind
