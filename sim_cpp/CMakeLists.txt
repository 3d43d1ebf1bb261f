# hybrid_vio.sim._native: the simulator's per-pixel kernels as a pybind11 module of its own.
# The simulator is a host tool, not part of the onboard runtime: this target links nothing of
# hvio_runtime (and no libtorch), and a Jetson/aarch64 build turns it off (HVIO_BUILD_SIM=OFF).
# Single-threaded per call: frames are rendered in parallel by worker processes.
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
file(GLOB HVIO_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
pybind11_add_module(_native ${HVIO_SIM_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/python/module.cpp)
target_include_directories(_native PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
# -fno-math-errno: sqrt/exp inline without errno bookkeeping (no change to any value);
# -Wno-psabi: the 8-lane helpers are always inlined into the AVX2 function, no ABI crosses
target_compile_options(_native PRIVATE -Wall -Wextra -Wno-unused-parameter -Wno-psabi -fno-math-errno)
set_target_properties(_native PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${HVIO_SIM_PACKAGE_DIR})
