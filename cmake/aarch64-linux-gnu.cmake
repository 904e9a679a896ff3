# Cross-compiling for 64-bit ARM Linux with Debian's g++-aarch64-linux-gnu and the arm64 dev packages of
# multiarch (dpkg --add-architecture arm64): the libraries live in /usr/lib/aarch64-linux-gnu, the headers in
# /usr/include (shared with the host). The tests run under qemu-user (CMAKE_CROSSCOMPILING_EMULATOR), so
# CTest and gtest_discover_tests run the aarch64 binaries directly. scripts/test-aarch64.sh drives it.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
# find_package and find_library search <prefix>/lib/aarch64-linux-gnu first (the arm64 packages' configs).
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
# Never pick up the host's x86-64 libraries: look only in the arm64 multiarch folders for libraries, and
# in the shared /usr for headers and arch-independent CMake configs (Eigen, nlohmann-json, CLI11).
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
# No `-L /usr/aarch64-linux-gnu`: that prefix holds the cross toolchain's own glibc (libc6-arm64-cross), whose
# ld.so would then load the multiarch libc6:arm64 of /lib/aarch64-linux-gnu next to libtbb and libstdc++ —
# two glibc builds in one process, and pthread_create spins for ever (seen with qemu 7.2). Without a prefix
# qemu runs the multiarch loader, /lib/ld-linux-aarch64.so.1, and every library comes from libc6:arm64.
if(NOT CMAKE_CROSSCOMPILING_EMULATOR)
  find_program(GH_QEMU_AARCH64 NAMES qemu-aarch64-static qemu-aarch64)
  if(GH_QEMU_AARCH64)
    set(CMAKE_CROSSCOMPILING_EMULATOR "${GH_QEMU_AARCH64}")
  endif()
endif()
