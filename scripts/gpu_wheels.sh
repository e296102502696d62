#!/usr/bin/env bash
# The wheels the GPU machine's Python image lacks, for bench/gpu_check.sh to install there.
# That image (the device tool's KINDS.md) has numba, numba-cuda, numpy, h5py, pyyaml, scipy,
# tqdm and pytest but not pydantic or shapely, which the engine's case and geometry need; vtk
# is only imported when VTK output is written. Binary wheels for CPython 3.12 on x86-64 (the
# image's), or for PYTHON_VERSION; they total about 6 MB.
#   scripts/gpu_wheels.sh [DEST]        (default .whl, which .gitignore keeps out of git)
set -euo pipefail
cd "$(dirname "$0")/.."
dest=${1:-.whl}
version=${PYTHON_VERSION:-3.12}
# The versions this project's own environment is tested with.
wheels=(pydantic==2.14.4 pydantic-core==2.50.5 annotated-types==0.8.0 typing-inspection==0.4.5
        typing-extensions==4.16.0 shapely==2.2.0)
rm -rf "$dest"
mkdir -p "$dest"
platforms=()
for p in manylinux_2_28 manylinux_2_27 manylinux_2_17 manylinux2014 manylinux1; do
  platforms+=(--platform "${p}_x86_64")
done
python3 -m pip download -q --disable-pip-version-check --no-deps --only-binary=:all: \
  --python-version "$version" --implementation cp "${platforms[@]}" -d "$dest" "${wheels[@]}"
du -sh "$dest"
