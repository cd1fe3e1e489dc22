// The Python binding of the compiled core: validated, C-contiguous float64 arrays in,
// new arrays out. Validation and messages stay in Python (quadtraj.planning); failures
// here raise quadtraj.NumericalError.
// Its functions are defined in planning.cpp, flight.cpp and limits.cpp, one per room.
#include <nanobind/nanobind.h>

#include <exception>

#include "common.hpp"
#define QUADTRAJ_IMPORT_NUMPY
#include "numpy_arrays.hpp"
#include "quadtraj/buffer.hpp"  // quadtraj::SingularSystem

namespace nb = nanobind;

NB_MODULE(_core, m) {
    if (_import_array() < 0) throw nb::python_error();  // NumPy's C API (numpy_arrays.hpp)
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
    quadtraj::bind::bind_planning(m);
    quadtraj::bind::bind_flight(m);
    quadtraj::bind::bind_limits(m);
}
