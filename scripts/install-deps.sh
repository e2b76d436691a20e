#!/usr/bin/env bash
# Installs, with apt-get, the Debian 12 packages that dgcs needs and that are missing. Safe to
# run again: when everything is present it only asks dpkg and exits (no apt-get update).
# Works as root, or through sudo. CUDA is not installed here: the build uses /usr/local/cuda
# where it exists and builds everything but kernels/ where it does not.
set -euo pipefail

required=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev coinor-libipopt-dev libfcl-dev libccd-dev
  liblapack-dev libblas-dev                  # -llapack -lblas: Ipopt's pkg-config and libdgcs_hsl.so
  libopencv-core-dev libopencv-imgproc-dev   # only core + imgproc: libopencv-dev is huge
  nlohmann-json3-dev zlib1g-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3-numpy                              # tests read .npy/.npz files back with numpy.load
  openmpi-bin libopenmpi-dev                 # `mpirun dgcs dataset generate` (optional at build time; CI tests 2 ranks)
)
optional=(clang libclang-rt-14-dev)          # the libFuzzer target only (its runtime is a Recommends)

missing() {  # prints the given packages that are not installed
  local installed
  installed=$(dpkg-query -W -f='${Package} ${Status}\n' "$@" 2>/dev/null | awk '$NF == "installed" {print $1}' || true)
  local p
  for p in "$@"; do
    grep -qxF "$p" <<<"$installed" || echo "$p"
  done
}

mapfile -t need < <(missing "${required[@]}")
mapfile -t want < <(missing "${optional[@]}")
todo=("${need[@]}" "${want[@]}")
if [ ${#todo[@]} -eq 0 ]; then
  echo "install-deps: all packages are present"
  exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
  sudo=()
elif command -v sudo >/dev/null 2>&1; then
  sudo=(sudo)
else
  echo "install-deps: missing packages (${todo[*]}), and neither root nor sudo to install them" >&2
  exit 1
fi
# A fresh machine may be running its own apt at boot: wait for the lock instead of failing.
apt=("${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get -y -q -o Dpkg::Use-Pty=0 -o DPkg::Lock::Timeout=600)

echo "install-deps: installing ${todo[*]}"
"${apt[@]}" update || echo "install-deps: warning: apt-get update failed; trying the package lists at hand" >&2
if [ ${#need[@]} -gt 0 ]; then
  "${apt[@]}" install --no-install-recommends "${need[@]}"
fi
for p in "${want[@]}"; do
  "${apt[@]}" install --no-install-recommends "$p" ||
    echo "install-deps: warning: could not install $p (optional: only the fuzz target needs it)" >&2
done

mapfile -t still < <(missing "${required[@]}")
if [ ${#still[@]} -gt 0 ]; then
  echo "install-deps: still missing after apt-get: ${still[*]}" >&2
  exit 1
fi
echo "install-deps: done"
