# hybrid_vio onboard runtime: library (estimator, inference), hvio-run, Python extension, tests.
# Dependencies come in through find_package and imported targets only, so a Jetson's own
# GTSAM / OpenCV / ONNX Runtime installs work too. No host-specific compiler flags: the same
# tree cross-builds for aarch64 with a toolchain file.
cmake_minimum_required(VERSION 3.18)
project(hvio_runtime VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
# Installed binaries find their libraries where they were linked; a relocatable package (the
# aarch64 tarball, tools/cross/package.sh) sets it OFF with CMAKE_INSTALL_RPATH=$ORIGIN/../lib.
if(NOT DEFINED CMAKE_INSTALL_RPATH_USE_LINK_PATH)
  set(CMAKE_INSTALL_RPATH_USE_LINK_PATH ON)
endif()

option(HVIO_BUILD_TESTS "Build the GoogleTest suite" ON)
option(HVIO_BUILD_PYTHON "Build the hybrid_vio._runtime extension module" ON)
set(HVIO_PYTHON_PACKAGE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../hybrid_vio" CACHE PATH
    "Where the extension module is written (the editable Python package)")
set(HVIO_DEFAULT_ORT_LIBRARY "libonnxruntime.so" CACHE STRING
    "ONNX Runtime library dlopen()ed when neither the config nor HVIO_ORT_LIBRARY names one")

find_package(GTSAM REQUIRED)
# IncrementalFixedLagSmoother lives in gtsam_unstable up to GTSAM 4.1 and in gtsam from 4.2.
find_package(GTSAM_UNSTABLE QUIET)
set(HVIO_GTSAM_LIBS gtsam)
# GTSAM's installed libraries carry no RPATH of their own, so libgtsam's dependency
# libmetis-gtsam.so must be found through ours: DT_RPATH (unlike DT_RUNPATH) also serves the
# dependencies of our dependencies.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_link_options(-Wl,--disable-new-dtags)
endif()
if(TARGET gtsam_unstable)
  list(APPEND HVIO_GTSAM_LIBS gtsam_unstable)
elseif(GTSAM_VERSION VERSION_LESS 4.2)
  message(FATAL_ERROR "GTSAM ${GTSAM_VERSION} needs gtsam_unstable (fixed-lag smoothers); build it with GTSAM_BUILD_UNSTABLE=ON")
endif()
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs video features2d calib3d)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)
find_package(Boost REQUIRED COMPONENTS serialization system filesystem thread timer chrono)

# ONNX Runtime: headers only at build time (the library is dlopen()ed, see onnx_model.h).
find_path(ONNXRUNTIME_INCLUDE_DIR onnxruntime_cxx_api.h
          HINTS ${ONNXRUNTIME_ROOT} ENV ONNXRUNTIME_ROOT
          PATH_SUFFIXES include include/onnxruntime include/onnxruntime/core/session)
if(NOT ONNXRUNTIME_INCLUDE_DIR)
  message(FATAL_ERROR "ONNX Runtime headers not found: set ONNXRUNTIME_ROOT (tools/setup/onnxruntime_sdk.sh)")
endif()
# libdeflate: PNG frames inflate about twice as fast as with zlib (io/png_grey.h).
find_path(LIBDEFLATE_INCLUDE_DIR libdeflate.h)
find_library(LIBDEFLATE_LIBRARY deflate)
if(NOT LIBDEFLATE_INCLUDE_DIR OR NOT LIBDEFLATE_LIBRARY)
  message(FATAL_ERROR "libdeflate not found: install libdeflate-dev (tools/setup/apt.sh)")
endif()

add_library(onnxruntime_headers INTERFACE)
target_include_directories(onnxruntime_headers SYSTEM INTERFACE ${ONNXRUNTIME_INCLUDE_DIR})

# One folder per domain (core, io, frontend, backend, inference, ...): a new .cpp joins the
# library by being there.
file(GLOB_RECURSE HVIO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
find_package(Threads REQUIRED)  # io/image_prefetcher: decoding beside the pipeline thread
add_library(hvio_runtime ${HVIO_SOURCES})
target_include_directories(hvio_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(hvio_runtime
  PUBLIC ${HVIO_GTSAM_LIBS} Eigen3::Eigen ${OpenCV_LIBS} yaml-cpp nlohmann_json::nlohmann_json
         Boost::serialization Boost::system Boost::filesystem Boost::thread Boost::timer Boost::chrono Threads::Threads
  PRIVATE onnxruntime_headers ${LIBDEFLATE_LIBRARY} ${CMAKE_DL_LIBS})
target_include_directories(hvio_runtime SYSTEM PRIVATE ${LIBDEFLATE_INCLUDE_DIR})
set(HVIO_DEFAULT_RELIABILITY_MODEL "${CMAKE_CURRENT_SOURCE_DIR}/../models/reliability/reliability.onnx" CACHE STRING
    "reliability_net model estimator.weight_mode learned loads when neither the config nor HVIO_RELIABILITY_MODEL names one")
# This tree's paths go to the few files that use them, not to the whole target: a target-wide
# path changes every object's compile line in each new tree (a clone, a work tree) and so
# defeats ccache.
function(hvio_file_definitions file)
  set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/${file} APPEND PROPERTY COMPILE_DEFINITIONS ${ARGN})
endfunction()
hvio_file_definitions(src/inference/onnx_model.cpp HVIO_DEFAULT_ORT_LIBRARY="${HVIO_DEFAULT_ORT_LIBRARY}")
hvio_file_definitions(src/frontend/reliability_weight.cpp
                      HVIO_DEFAULT_RELIABILITY_MODEL="${HVIO_DEFAULT_RELIABILITY_MODEL}")
# census.model empty: the shipped detector (docs/census.md).
hvio_file_definitions(src/census/census_runner.cpp
                      HVIO_DEFAULT_DETECTOR_MODEL="${CMAKE_CURRENT_SOURCE_DIR}/../models/detector/uodd_detector.onnx")
# loop.vocabulary empty: the shipped bag-of-words vocabulary (docs/loop_closure.md).
hvio_file_definitions(src/loop/loop_closer.cpp
                      HVIO_DEFAULT_VOCABULARY="${CMAKE_CURRENT_SOURCE_DIR}/../models/vocabulary/orb_k10_l4.bow")
target_compile_options(hvio_runtime PRIVATE -Wall -Wextra -Wno-unused-parameter)

add_executable(hvio-run apps/hvio_run.cpp)
target_link_libraries(hvio-run PRIVATE hvio_runtime)
install(TARGETS hvio-run RUNTIME DESTINATION bin)

if(HVIO_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  # module.cpp plus one bind_<domain>.cpp per domain (declared in python/bindings.h).
  file(GLOB HVIO_BINDING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/python/*.cpp)
  pybind11_add_module(_runtime ${HVIO_BINDING_SOURCES})
  target_link_libraries(_runtime PRIVATE hvio_runtime)
  set_target_properties(_runtime PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${HVIO_PYTHON_PACKAGE_DIR})
endif()

# The simulator's kernels (hybrid_vio.sim._native): a host tool built beside the runtime, never
# linked into it; off by default when cross-compiling (a Jetson needs only the runtime).
if(CMAKE_CROSSCOMPILING)
  set(HVIO_BUILD_SIM_DEFAULT OFF)
else()
  set(HVIO_BUILD_SIM_DEFAULT ON)
endif()
option(HVIO_BUILD_SIM "Build the simulator's kernel module hybrid_vio.sim._native (sim_cpp/)" ${HVIO_BUILD_SIM_DEFAULT})
if(HVIO_BUILD_SIM)
  set(HVIO_SIM_PACKAGE_DIR "${HVIO_PYTHON_PACKAGE_DIR}/sim")
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../sim_cpp ${CMAKE_BINARY_DIR}/sim)
endif()

if(HVIO_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB HVIO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.cpp)
  # factor_jacobians.cpp: the one translation unit that may include GTSAM 4.1's factorTesting.h.
  add_executable(hvio_tests ${HVIO_TEST_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/tests/factor_jacobians.cpp)
  target_link_libraries(hvio_tests PRIVATE hvio_runtime GTest::gtest_main)
  foreach(test_file test_config test_onnx_parity test_detector test_frontend_io test_census test_learned_weight)
    hvio_file_definitions(tests/${test_file}.cpp HVIO_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
                          HVIO_TEST_FIXTURES_DIR="${CMAKE_BINARY_DIR}/test_fixtures")
  endforeach()
  gtest_discover_tests(hvio_tests DISCOVERY_TIMEOUT 60)
endif()
