# Quickstart targets: each creates .venv if missing and installs the package into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/paper

.PHONY: lint paper test bench profile-lanes bench-rotorpy install clean gains compare docs examples mutants golden firmware-check gpu-check bench-gpu

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# The install ends by compiling the common simulation kernels into numba's cache (a minute
# or a few, once per version): every later command, and every test worker, loads them.
$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test]"
	$(BIN)/quadsmc compile
	touch $(STAMP)

install: $(STAMP)

DOCS_STAMP := $(VENV)/.installed-docs
$(DOCS_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[test,docs]"
	touch $(DOCS_STAMP)

paper: $(STAMP)
	$(BIN)/quadsmc run paper --out $(OUT)

# The suite runs on every core (at most 4: each worker loads the kernels the install compiled,
# and compiles those of rarer option sets itself), in
# pytest-xdist workers; TEST_WORKERS=0 runs it in this process.
TEST_WORKERS ?= auto
test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --maxprocesses 4 --dist loadgroup

# Lint, format, types and the layers (docs/architecture.md): ruff, mypy, import-linter.
LINT_STAMP := $(VENV)/.installed-lint
$(LINT_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[test,lint]"
	touch $(LINT_STAMP)

LINTED := src tests tools benchmarks examples
lint: $(LINT_STAMP)
	$(BIN)/ruff check $(LINTED)
	$(BIN)/ruff format --check $(LINTED)
	$(BIN)/mypy
	$(BIN)/lint-imports

# Tuned gains shipped with the package: every baseline gets the same budget and cost on the
# tuning scenario (which differs from the evaluation scenarios); studies resume from out/gains.
BASELINES := pid backstepping integral_backstepping smc smc_boundary_layer super_twisting adaptive_smc
GAINS_BUDGET ?= 300
gains: $(STAMP)
	mkdir -p out/gains
	for c in $(BASELINES); do \
	  $(BIN)/quadsmc tune $$c --scenario tuning --budget $(GAINS_BUDGET) --no-progress \
	    --out src/quadsmc/gains/$$c.toml --storage sqlite:///out/gains/$$c.db || exit 1; \
	done

# Every controller and ablation on the paper scenario, the evaluation scenarios and the d_z sweep.
EVAL_SCENARIOS := no_disturbance roll_torque_step model_error_plus30 model_error_minus30
compare: $(STAMP)
	$(BIN)/quadsmc compare paper --out out/compare
	for s in $(EVAL_SCENARIOS); do $(BIN)/quadsmc compare $$s --out out/compare/$$s || exit 1; done
	$(BIN)/quadsmc compare paper --out out/compare/dz_sweep --window 20:30 \
	  --sweep disturbance.3.amplitude=0,10,20,30

# Every example script, each writing the figure the docs show into docs/generated/.
examples: $(STAMP)
	for f in examples/[a-z]*.py; do echo "example $$f"; MPLBACKEND=Agg $(BIN)/python $$f || exit 1; done

# The documentation site into out/site, warnings as errors (after the examples it shows);
# then tools/check_docs_site.py: the site loads nothing from the network, and its formulas
# render in headless Chromium with the network blocked (skipped without a Chromium unless
# QUADSMC_REQUIRE_BROWSER=1, as .ci/run sets).
docs: $(DOCS_STAMP) examples
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict
	$(BIN)/python tools/check_docs_site.py out/site

# The mutation harness (docs/mutants.md): every listed wrong version of the code must be
# caught by the tests CI runs. Not part of `make test` (each mutant recompiles the kernels).
mutants: $(STAMP)
	OPENBLAS_NUM_THREADS=1 $(BIN)/python tools/mutants.py

bench: $(STAMP)
	mkdir -p out
	$(BIN)/python benchmarks/bench_engine.py --json out/bench.json

# Where the lane kernel's time goes, by instruction (Linux perf and objdump; one core).
profile-lanes: $(STAMP)
	$(BIN)/python benchmarks/profile_lanes.py

# Against RotorPy's batched simulator (docs/performance.md, "Against RotorPy"). Only this
# target installs PyTorch and RotorPy's batched extras into .venv. TORCH names the torch
# requirement; where pip would pick a CUDA build (PyPI's Linux wheel), name a CPU build,
# e.g. TORCH=/path/to/torch-2.13.0+cpu-cp311-cp311-manylinux_2_28_x86_64.whl.
TORCH ?= torch==2.13.0
TORCH_STAMP := $(VENV)/.installed-torch
$(TORCH_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet $(TORCH) torchdiffeq roma opt-einsum
	touch $(TORCH_STAMP)

bench-rotorpy: $(TORCH_STAMP)
	mkdir -p out
	$(BIN)/python benchmarks/bench_rotorpy.py --json out/bench_rotorpy.json \
	  --markdown out/bench_rotorpy.md

clean:
	rm -rf $(VENV) out .pytest_cache

# The golden numbers (tools/golden.py): the paper run, a comparison table and a 512-run Monte
# Carlo store, checked bit for bit against tests/golden (the tests hold them to 1e-9).
# The C flight code cross-compiled for a Cortex-M4F: size, stack, operation count
# (needs Debian's gcc-arm-none-eabi and libnewlib-arm-none-eabi; docs/flight.md).
firmware-check: $(STAMP)
	$(BIN)/python tools/firmware_check.py

# The GPU backend (quadsmc.sim.gpu) needs NVIDIA's numba-cuda and the CUDA 12 compiler
# libraries (about 750 MB): a venv of its own, so that make test keeps numba's own CUDA
# simulator. gpu-check compiles the device code for a Hopper GPU without one; bench-gpu
# measures it where a GPU is (and says "not measured" where none is). GPU_PYTHON=python3
# uses an interpreter that has them already (a GPU machine's image) instead of the venv.
GPU_VENV := .venv-gpu
GPU_PYTHON ?= $(GPU_VENV)/bin/python
$(GPU_VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(GPU_VENV)
	$(GPU_VENV)/bin/python -m pip install --quiet --upgrade pip
	$(GPU_VENV)/bin/python -m pip install --quiet -e ".[gpu]"
	touch $@

GPU_DEPS := $(if $(filter $(GPU_VENV)/bin/python,$(GPU_PYTHON)),$(GPU_VENV)/.installed)
gpu-check: $(GPU_DEPS)
	$(GPU_PYTHON) tools/gpu_check.py

bench-gpu: $(GPU_DEPS)
	mkdir -p out
	$(GPU_PYTHON) benchmarks/bench_gpu.py --json out/bench-gpu.json

golden: $(STAMP)
	$(BIN)/python tools/golden.py
