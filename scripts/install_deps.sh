#!/usr/bin/env bash
# Installs every build and run-time dependency from Debian 12 packages. Idempotent: packages that are
# already installed are skipped, so running it again is quick. Needs root (or sudo).
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libtorch-dev            # LibTorch 1.13 (CPU): the networks
  libopenblas0-pthread    # makes LibTorch's matmul ~5x faster than the reference BLAS
  libdnnl-dev             # oneDNN headers: Winograd 3x3 convolutions in the GRU (same libdnnl as LibTorch)
  ocl-icd-opencl-dev      # only Recommended by libdnnl-dev, but dnnl-config.cmake requires OpenCL's headers
  colmap                  # SfM (feature extraction, matching, mapper, undistorter) on CPU
  libopencv-dev           # images, remap, undistortion, SGBM
  libeigen3-dev           # geometry
  libopen3d-dev           # PLY, normals, Poisson meshing, ray casting
  libpcl-dev              # point-cloud utilities
  libceres-dev            # robust Sim(3) alignment
  libgtest-dev libgmock-dev
  libmatio-dev libhdf5-dev  # DTU .mat observation masks (matio's pkg-config names -lhdf5)
  nlohmann-json3-dev      # JSON summaries and reports
  libcli11-dev            # command-line parsing
  libnanoflann-dev        # KD-trees for the DTU evaluation and fusion
  libembree-dev           # Embree 3 headers for the synthetic renderer (the library comes with Open3D)
  openmpi-bin libopenmpi-dev  # MPI: `mpirun -n N igev_mvs depth|fuse` spreads views over ranks (cluster/)
  libjs-three             # three.js r111 (+ OrbitControls, PLYLoader), copied beside every report.html
  chromium                # headless browser of the report's browser test (report/browser_test)
  clang libclang-rt-14-dev  # libFuzzer + ASan/UBSan runtimes for the reader fuzz targets (scripts/fuzz.sh)
  # Photographs and textures for the synthetic training data (igev_synth --texture-dir); licences in data/README.md
  mypaint-data-extras     # paper/canvas textures, CC0-1.0
  mate-backgrounds        # nature photographs, GPL-2+ (Ubuntu-Mate-* files CC-BY-SA-4.0)
  colobot-common-textures # game terrain textures, GPL-3+
  plasma-workspace-wallpapers  # KDE wallpapers (photographs and art), GPL-2+: the wide bank only
  ukui-wallpapers         # desktop photographs, CC-BY-SA-3.0: the wide bank only
  lomiri-wallpapers       # two wallpapers, CC-BY-SA / CC-BY / CC0: the wide bank only
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null; then SUDO="sudo"; else
    echo "install_deps: need root to install: ${missing[*]}" >&2; exit 1
  fi
fi

echo "install_deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
if ! $SUDO apt-get update -q; then
  echo "install_deps: 'apt-get update' failed; check the network / apt sources" >&2
  exit 1
fi
if ! $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"; then
  echo "install_deps: could not install some of: ${missing[*]}" >&2
  for p in "${missing[@]}"; do
    apt-cache policy "$p" | grep -q 'Candidate: (none)' && echo "  package '$p' is not available in the configured apt sources" >&2
  done
  exit 1
fi
echo "install_deps: done"
