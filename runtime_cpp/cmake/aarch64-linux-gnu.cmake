# CMake toolchain: aarch64 (Jetson / any arm64 Linux) with Debian's cross compiler
# (g++-aarch64-linux-gnu) against the arm64 sysroot of tools/cross/sysroot.sh.
#   -DHVIO_AARCH64_SYSROOT=<dir>   the sysroot (or env HVIO_AARCH64_SYSROOT)
#   -DHVIO_AARCH64_EXTRA_ROOTS=... prefixes outside the sysroot that hold arm64 packages
#                                  (the cross-built GTSAM, the ONNX Runtime headers)
# Generic ARMv8-A code (no -mcpu): the same binary runs on every Jetson (Xavier, Orin) and under
# qemu-user. Used for GTSAM and the runtime alike (tools/setup/cross_aarch64.sh).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

if(NOT HVIO_AARCH64_SYSROOT)
  set(HVIO_AARCH64_SYSROOT "$ENV{HVIO_AARCH64_SYSROOT}")
endif()
if(NOT HVIO_AARCH64_SYSROOT OR NOT EXISTS "${HVIO_AARCH64_SYSROOT}/usr/include/aarch64-linux-gnu")
  message(FATAL_ERROR "aarch64 toolchain: HVIO_AARCH64_SYSROOT='${HVIO_AARCH64_SYSROOT}' is not an arm64 sysroot "
                      "(make it with tools/cross/sysroot.sh)")
endif()
if(NOT HVIO_AARCH64_EXTRA_ROOTS)
  set(HVIO_AARCH64_EXTRA_ROOTS "$ENV{HVIO_AARCH64_EXTRA_ROOTS}")
endif()
# try_compile projects see these variables too.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES HVIO_AARCH64_SYSROOT HVIO_AARCH64_EXTRA_ROOTS)
set(CMAKE_SYSROOT "${HVIO_AARCH64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH "${HVIO_AARCH64_SYSROOT}" ${HVIO_AARCH64_EXTRA_ROOTS})
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
# The sysroot's libraries name each other (libopencv_imgcodecs -> libgdal -> ...): the linker
# follows those names inside the sysroot, not on the host.
set(_hvio_rpath_link "-Wl,-rpath-link,${HVIO_AARCH64_SYSROOT}/lib/aarch64-linux-gnu -Wl,-rpath-link,${HVIO_AARCH64_SYSROOT}/usr/lib/aarch64-linux-gnu")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${_hvio_rpath_link}")
set(CMAKE_SHARED_LINKER_FLAGS_INIT "${_hvio_rpath_link}")
# Build-tree binaries (gtest discovery, ctest) run under qemu-user with the sysroot's loader.
find_program(HVIO_QEMU_AARCH64 NAMES qemu-aarch64-static qemu-aarch64)
if(HVIO_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR "${HVIO_QEMU_AARCH64};-L;${HVIO_AARCH64_SYSROOT}")
endif()
