// Small building blocks of the compiled solvers: a growable scratch buffer and the error
// of a singular system.
#pragma once

#include <cstddef>
#include <memory>
#include <stdexcept>

namespace quadtraj {

// Raised when a pivot is not positive or not finite: the system is singular in floating
// point.
struct SingularSystem : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// A buffer that grows on demand and is never shrunk; its contents are not initialised
// (every cell is written before it is read), so growing a large one costs no zeroing pass.
template <class T>
class Buffer {
public:
    T* grown(std::size_t size) {
        if (size_ < size) {
            data_.reset(new T[size]);
            size_ = size;
        }
        return data_.get();
    }
    // the cells as they are (for a buffer another step filled; shallow const: the cells of
    // a const buffer are not written through it by convention)
    T* data() const { return data_.get(); }
    std::size_t bytes() const { return size_ * sizeof(T); }  // the capacity held

private:
    std::unique_ptr<T[]> data_;
    std::size_t size_ = 0;
};

}  // namespace quadtraj
