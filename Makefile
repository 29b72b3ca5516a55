# The two set-up commands of the README: `make demo` and `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
export MUJOCO_GL ?= osmesa
export PYOPENGL_PLATFORM ?= osmesa

$(BIN)/exoglove: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	# torch first and pinned: pip then takes the CPU wheel instead of a multi-GB CUDA build
	$(BIN)/pip install --quiet torch==2.13.0
	$(BIN)/pip install --quiet -e '.[test]'
	touch $@

.PHONY: install demo test
install: $(BIN)/exoglove

# Main job on its offline default: a synthetic tomato-can reference, imported, shown.
demo: install
	$(BIN)/exoglove reference synth 005_tomato_soup_can --grasp power --out runs/demo/references/005_tomato_soup_can-synthetic-power.npz
	$(BIN)/exoglove reference import runs/demo/references/005_tomato_soup_can-synthetic-power.npz --out runs/demo/imported --json
	$(BIN)/exoglove reference show runs/demo/references/005_tomato_soup_can-synthetic-power.npz --png runs/demo/005_tomato_soup_can-synthetic-power.png

test: install
	$(BIN)/python -m pytest -q
