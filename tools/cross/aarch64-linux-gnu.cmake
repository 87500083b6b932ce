# CMake toolchain of liod's arm64 (aarch64) build: Debian's cross compiler
# (crossbuild-essential-arm64) against a sysroot of Debian 12's arm64 libraries, and qemu-user as
# the emulator that runs the built binaries (ctest, gtest discovery, the idl-free build steps).
#   cmake -S . -B build-arm64 -G Ninja -DCMAKE_TOOLCHAIN_FILE=tools/cross/aarch64-linux-gnu.cmake \
#     -DLIOD_ARM64_SYSROOT=/abs/path/sysroot
# tools/cross/arm64 makes the sysroot (mmdebstrap, nothing installed on the host) and runs all of it.
# The sysroot defaults to <build dir>/sysroot (tools/cross/arm64's place for it).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

if(NOT LIOD_ARM64_SYSROOT)
  if(DEFINED ENV{LIOD_ARM64_SYSROOT})
    set(LIOD_ARM64_SYSROOT "$ENV{LIOD_ARM64_SYSROOT}")
  else()
    set(LIOD_ARM64_SYSROOT "${CMAKE_BINARY_DIR}/sysroot")
  endif()
endif()
set(LIOD_ARM64_SYSROOT "${LIOD_ARM64_SYSROOT}" CACHE PATH "Root of the arm64 libraries and headers")
# try_compile projects read this file again in their own binary directory: pass the path on.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES LIOD_ARM64_SYSROOT)
if(NOT EXISTS "${LIOD_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu")
  message(FATAL_ERROR "No arm64 sysroot at ${LIOD_ARM64_SYSROOT} (tools/cross/arm64 makes one)")
endif()
set(CMAKE_SYSROOT "${LIOD_ARM64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH "${LIOD_ARM64_SYSROOT}")
# Libraries, headers and CMake packages from the sysroot only; programs (idlc, python3, help2man)
# from the host.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# pkg-config: the sysroot's .pc files, their paths prefixed with the sysroot.
set(ENV{PKG_CONFIG_LIBDIR}
    "${LIOD_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${LIOD_ARM64_SYSROOT}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${LIOD_ARM64_SYSROOT}")
unset(ENV{PKG_CONFIG_PATH})

# Built executables run under qemu-user with the sysroot's dynamic loader and libraries
# (add_test of a built target, gtest_discover_tests).
find_program(LIOD_QEMU_AARCH64 qemu-aarch64 qemu-aarch64-static NO_CMAKE_FIND_ROOT_PATH)
if(LIOD_QEMU_AARCH64)
  set(CMAKE_CROSSCOMPILING_EMULATOR "${LIOD_QEMU_AARCH64};-L;${LIOD_ARM64_SYSROOT}")
endif()
