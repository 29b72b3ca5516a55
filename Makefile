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

.PHONY: install demo test test-quick
install: $(BIN)/exoglove

# Main job on its offline default: `exoglove run` with the demo config (synthetic tomato-can reference,
# small budgets, every figure and video, report.html) into runs/demo.
demo: install
	$(BIN)/exoglove run --config demo --out runs/demo

test: install
	$(BIN)/python -m pytest -q -n auto --dist loadfile

# The inner loop: everything but the tests marked slow (training, searches, MJX compiles, whole pipelines).
test-quick: install
	$(BIN)/python -m pytest -q -n auto --dist loadfile -m "not slow"
