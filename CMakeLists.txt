cmake_minimum_required(VERSION 3.18...3.31)
project(quadtraj_core LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(QUADTRAJ_NATIVE "Optimise for this machine's processor (-march=native)" OFF)
option(QUADTRAJ_WERROR "Treat compiler warnings as errors" OFF)

find_package(Python 3.11 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE nanobind_ROOT)
find_package(nanobind CONFIG REQUIRED)
# NumPy's C API makes plan_one's result arrays (cpp/bindings/numpy_arrays.hpp)
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "import numpy; print(numpy.get_include())"
  OUTPUT_STRIP_TRAILING_WHITESPACE OUTPUT_VARIABLE quadtraj_numpy_include
  RESULT_VARIABLE quadtraj_numpy_found)
if(NOT quadtraj_numpy_found EQUAL 0)
  message(FATAL_ERROR "NumPy's headers are needed to build quadtraj._core (pip install numpy)")
endif()
find_package(Threads REQUIRED)

nanobind_add_module(_core NB_STATIC
  cpp/bindings/module.cpp cpp/bindings/planning.cpp cpp/bindings/flight.cpp cpp/bindings/limits.cpp)
target_include_directories(_core PRIVATE cpp/include)
target_include_directories(_core SYSTEM PRIVATE "${quadtraj_numpy_include}")
target_link_libraries(_core PRIVATE Threads::Threads)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(_core PRIVATE -O3 -Wall -Wextra -Wpedantic -Wno-psabi)
  # no fused multiply-adds: the flight loop reproduces the Python arithmetic bit for bit
  target_compile_options(_core PRIVATE -ffp-contract=off)
  if(QUADTRAJ_WERROR)
    target_compile_options(_core PRIVATE -Werror)
  endif()
  # GCC's vectoriser turns the solvers' small fixed-size loops into half-vector code whose
  # 16-byte loads read values just stored as 8-byte halves (a stalled store forwarding on the
  # chain from node to node); the solvers' paired lanes are explicit (lanes.hpp). Measured:
  # a 1000-segment plan 7% faster without it.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    set_source_files_properties(cpp/bindings/planning.cpp PROPERTIES COMPILE_OPTIONS "-fno-tree-vectorize")
  endif()
  if(QUADTRAJ_NATIVE)
    target_compile_options(_core PRIVATE -march=native)
  endif()
endif()

install(TARGETS _core LIBRARY DESTINATION quadtraj)
