#!/usr/bin/env bash
# Prepare what benchmarks/recipes/gpu_check.sh carries to the GPU machine (no internet there; Python 3.12 with
# JAX 0.11, flax, optax and orbax preinstalled): wheels for the rest of the MJX / Brax stack and the
# MyoSuite asset files the tomato-can scene reads (the myosuite wheel itself is over the carry limit).
# Run it here, from the repository root: bash benchmarks/recipes/gpu_bundle.sh   (writes gpu_bundle/, gitignored)
set -euo pipefail
BUNDLE=${BUNDLE:-gpu_bundle}
PY=${PY:-.venv/bin/python}
rm -rf "$BUNDLE" && mkdir -p "$BUNDLE/wheels" "$BUNDLE/assets"
# The versions this checkout's venv has (what CI tests); mujoco 3.6 wheels are manylinux_2_28, others
# manylinux2014. --no-deps: each one named, so nothing the device already has is shadowed.
PACKAGES="mujoco mujoco-mjx brax trimesh jaxopt ml-collections tensorboardx gymnasium farama-notifications cloudpickle
  tyro docstring-parser typeguard daqp filelock glfw pyyaml pillow"
PINS=$("$PY" -c "import sys, importlib.metadata as m; print(' '.join(f'{n}=={m.version(n)}' for n in sys.argv[1:]))" $PACKAGES)
"$PY" -m pip download --quiet --no-deps --dest "$BUNDLE/wheels" --platform manylinux2014_x86_64 \
  --platform manylinux_2_28_x86_64 --only-binary=:all: --python-version 3.12 $PINS
# The asset files the scene opens (found by tracing a scene build), copied with their layout under a
# stub package: exoglove finds MyoSuite's folder with importlib.util.find_spec and never imports it.
SITE=$("$PY" -c "import importlib.util, pathlib; print(pathlib.Path(importlib.util.find_spec('myosuite').origin).parent.parent)")
strace -f -e trace=openat -o "$BUNDLE/strace.txt" "$PY" -c \
  "from exoglove.sim.scene import build_scene; build_scene('005_tomato_soup_can', collision='mjx')" >/dev/null 2>&1
grep -v ENOENT "$BUNDLE/strace.txt" | grep -o "\"$SITE/myosuite/[^\"]*\"" | tr -d '"' | grep -v '\.py[c]*$' | sort -u |
  while read -r file; do
    [ -f "$file" ] || continue
    target="$BUNDLE/assets/${file#"$SITE"/}"
    mkdir -p "$(dirname "$target")" && cp "$file" "$target"
  done
rm "$BUNDLE/strace.txt"
: > "$BUNDLE/assets/myosuite/__init__.py"
du -sh "$BUNDLE"/wheels "$BUNDLE"/assets
# The reference both parts run: the tomato can's synthetic reference (synthesis needs mink, not carried).
"$PY" -m exoglove.cli reference synth 005_tomato_soup_can --out "$BUNDLE/reference.npz"
