#!/usr/bin/env bash
# The core modules cross-compiled for aarch64 (GH_CORE_ONLY: io's NPZ/PLY half, simd, body's model, splat, eval,
# text) and their unit tests run under qemu-user: proves the library builds and passes on 64-bit ARM with the
# portable (NEON) baseline kernels. Usage: scripts/test-aarch64.sh [BUILD_DIR] (default build-aarch64).
# Installs the cross toolchain and the arm64 dev packages (multiarch) when missing, as root or through sudo;
# idempotent. Prints how long each step took. `make test-aarch64` runs it; CI runs it after `make test`.
# `scripts/test-aarch64.sh --packages-only` installs the packages and stops (.ci/run does that in the background
# while the native build compiles).
set -euo pipefail
cd "$(dirname "$0")/.."
PACKAGES_ONLY=0
if [ "${1:-}" = --packages-only ]; then PACKAGES_ONLY=1; shift; fi
BUILD="${1:-build-aarch64}"
JOBS="${JOBS:-$(nproc)}"

# Host packages (the cross compiler, qemu, the arch-independent headers) and arm64 libraries.
# libc6:arm64 provides /lib/ld-linux-aarch64.so.1, the loader qemu runs the tests with (cmake/aarch64-linux-gnu.cmake).
PACKAGES=(g++-aarch64-linux-gnu qemu-user-static cmake ninja-build libeigen3-dev nlohmann-json3-dev libcli11-dev
  libc6:arm64 libtbb-dev:arm64 zlib1g-dev:arm64 libgtest-dev:arm64)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "test-aarch64: not root and no sudo" >&2; exit 1; }
  SUDO="sudo"
fi

t0=$(date +%s)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "test-aarch64: installing ${#missing[@]} packages: ${missing[*]}"
  dpkg --print-foreign-architectures | grep -qx arm64 || $SUDO dpkg --add-architecture arm64
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
t1=$(date +%s)
if [ "$PACKAGES_ONLY" = 1 ]; then
  echo "test-aarch64: packages $((t1 - t0)) s"
  exit 0
fi

cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DGH_CORE_ONLY=ON \
  -DCMAKE_TOOLCHAIN_FILE="$PWD/cmake/aarch64-linux-gnu.cmake"
cmake --build "$BUILD" -j "$JOBS"
t2=$(date +%s)

# Left out under emulation:
# - the two checks that run the test env's (x86-64) Python, which would have to exec the aarch64 tools itself
#   (qemu is not registered with binfmt_misc in a container);
# - three MiniLM cases that take minutes under qemu and check nothing specific to the architecture:
#   KernelBuildsAgree (aarch64 has one kernel build: it would compare the baseline with itself, 130 s),
#   RejectsBadTokenIds (its 512-token encode, 180 s) and BatchEqualsOneByOne (100 s). The golden comparison with
#   sentence-transformers stays (≈ 6 min under qemu): it is what proves the NEON encoder.
#   TokenStatesPoolToTheEmbedding (EncodeTokens' pooling, on the same kernels) is left out too, to keep the
#   qemu run's time as it was.
SKIP='^(io_npz_numpy_reads_ours|io_gaussian_ply_plyfile|MiniLm\.(KernelBuildsAgree|RejectsBadTokenIds|BatchEqualsOneByOne|TokenStatesPoolToTheEmbedding))$'
ctest --test-dir "$BUILD" --output-on-failure -j "$JOBS" -E "$SKIP"
t3=$(date +%s)

echo "test-aarch64: packages $((t1 - t0)) s, configure + build $((t2 - t1)) s, tests under qemu $((t3 - t2)) s"
