#!/usr/bin/env bash
# Builds a slim copy of a build tree for the GPU machine: the named programs, dgcs's own libraries
# where the programs' RUNPATH ($ORIGIN/../core, ../core/projection, ../cpu, ../kernels, ../scenes,
# ../scenes/dataset) finds them, and the system libraries the GPU machine lacks in DEST/devlibs.
# Everything is stripped; the total must stay under the 64 MiB that travels with a device call.
# Usage: scripts/device-bundle.sh DEST BUILD_DIR PROGRAM... (programs relative to BUILD_DIR)
# On the GPU machine: export LD_LIBRARY_PATH=$PWD/DEST/devlibs:/usr/local/cuda/lib64:$LD_LIBRARY_PATH
set -euo pipefail
dest=${1:?usage: device-bundle.sh DEST BUILD_DIR PROGRAM...}
build=${2:?usage: device-bundle.sh DEST BUILD_DIR PROGRAM...}
shift 2
[ $# -gt 0 ] || { echo "device-bundle.sh: name at least one program" >&2; exit 2; }
here=$(cd "$(dirname "$0")/.." && pwd)
bundle=${BUNDLE_LIBS:-$here/../shared/device/bundle-libs.sh}
[ -x "$bundle" ] || [ -f "$bundle" ] || { echo "device-bundle.sh: $bundle not found (set BUNDLE_LIBS)" >&2; exit 2; }

tmp=$(mktemp -d "${dest%/}.tmp.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/build"
progs=()
for p in "$@"; do
  [ -f "$build/$p" ] || { echo "device-bundle.sh: $build/$p not found" >&2; exit 1; }
  mkdir -p "$tmp/build/$(dirname "$p")"
  cp "$build/$p" "$tmp/build/$p"
  progs+=("$build/$p")
done
for lib in core/libdgcs_core.so core/projection/libdgcs_projection.so core/projection/libdgcs_hsl.so \
           core/projection/libdgcs_rusage_thread.so cpu/libdgcs_cpu.so kernels/libdgcs_kernels.so \
           scenes/libdgcs_scenes.so scenes/dataset/libdgcs_dataset.so; do
  [ -f "$build/$lib" ] || continue
  mkdir -p "$tmp/build/$(dirname "$lib")"
  cp "$build/$lib" "$tmp/build/$lib"
done
bash "$bundle" "$tmp/devlibs" "${progs[@]}" "$build/core/projection/libdgcs_hsl.so" > /dev/null
rm -f "$tmp"/devlibs/libdgcs_*
find "$tmp" -type f \( -name "*.so*" -o -perm -u+x \) -exec strip --strip-unneeded {} + 2> /dev/null || true
size=$(du -sm "$tmp" | cut -f1)
rm -rf "$dest"
mv "$tmp" "$dest"
trap - EXIT
echo "device-bundle.sh: ${size} MiB in $dest"
[ "$size" -lt 64 ] || { echo "device-bundle.sh: over 64 MiB: it will not travel" >&2; exit 1; }
