#!/usr/bin/env bash
# Installs the Debian packages the toolkit needs, only those missing.
# Non-interactive, idempotent: a second run checks with dpkg and returns in seconds.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config
  libeigen3-dev libsundials-dev libnlopt-cxx-dev catch2 libmujoco-dev
  nlohmann-json3-dev libcli11-dev libopenblas-pthread-dev
  python3-matplotlib python3-numpy
  libjs-three chromium  # fizzy view (three.js inlined) and its headless-browser test
  python3-pil ffmpeg    # report animations: matplotlib's Pillow (GIF) and ffmpeg (MP4) writers
  libopenmpi-dev openmpi-bin  # mpirun -n K fizzy optimize/study (optional in CMake; tested with K = 1, 2, 3)
  pybind11-dev python3-dev python3-pytest  # the fizzy Python module and its tests
  python3-scipy  # statistics of scripts/contact_compare.py and contact_fidelity.py (test_contact_fidelity.py)
  python3-torch  # examples/python/pg_torch.py and its (slow) test: PyTorch learning on VectorGoalEnv
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
