#!/usr/bin/env bash
# Installs every system dependency of the project on Debian 12 (bookworm). Idempotent.
# Uses sudo when not root. Later stages add their packages to PACKAGES below.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git ca-certificates python3 python3-pip python3-venv
  clang libclang-rt-14-dev clang-format
  libeigen3-dev libtbb-dev nlohmann-json3-dev libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev zlib1g-dev
  libopencv-dev libceres-dev libcgal-dev libopenmesh-dev libembree-dev libopenexr-dev libglfw3-dev
  libosmesa6-dev libtorch-dev libcurl4-openssl-dev openssl
  libx11-dev ffmpeg xvfb xauth libgl1-mesa-dri
)
# The tests' browser (make demo's index.html in headless Chromium): installed when the archive has it; where it
# cannot be installed the test that needs it skips with a message, and nothing else depends on it.
OPTIONAL=(chromium)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: not root and no sudo" >&2; exit 1; }
  SUDO="sudo"
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
else
  echo "install-deps: installing ${#missing[@]} packages: ${missing[*]}"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

opt_missing=()
for p in "${OPTIONAL[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || opt_missing+=("$p")
done
if [ ${#opt_missing[@]} -gt 0 ]; then
  echo "install-deps: installing the optional ${opt_missing[*]}"
  [ ${#missing[@]} -gt 0 ] || $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${opt_missing[@]}" ||
    echo "install-deps: warning: could not install ${opt_missing[*]}; the tests that need it will skip" >&2
fi
