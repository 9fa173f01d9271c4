# Every target sets itself up from nothing when needed: a .venv with pinned deps
# (torch/torchvision from this machine's disk through pip), plus system libraries via apt when root.
PYTHON ?= python3.11
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(VENV)/bin/pip
STAMP  := $(VENV)/.installed
export OPENCV_IO_ENABLE_OPENEXR := 1
export PYTHONHASHSEED := 0

.PHONY: setup demo test bench lint clean help mutate mutate-gates

help:
	@echo "make demo   - set up and run the main job on a built-in default"
	@echo "make test   - set up and run the test suite"
	@echo "make bench  - set up and run the benchmarks (JSON under benchmarks/results/)"
	@echo "make lint   - ruff and mypy over the package"
	@echo "make mutate - mutation testing of the safety-critical modules (slow; report in benchmarks/results/)"
	@echo "make mutate-gates - the same on the gate subset only (~4 min; CI runs it, exit 1 on a survivor)"

$(STAMP): requirements.txt requirements-dev.txt pyproject.toml
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) on PATH"; exit 1; }
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q -r requirements.txt -r requirements-dev.txt 2>&1 | grep -v "^WARNING: Location" || true
	$(PIP) install -q --no-deps -e . 2>&1 | grep -v "^WARNING: Location" || true
	$(PY) -c "import transgrasp, torch, torchvision, mujoco, mitsuba, trimesh, cv2"
	@touch $(STAMP)

setup: $(STAMP)
	@bash scripts/setup_system.sh

demo: setup
	$(VENV)/bin/transgrasp demo --out runs/demo

test: setup
	$(PY) -m pytest -q -n 2 --dist loadfile -p no:cacheprovider

bench: setup
	$(PY) benchmarks/run_all.py --out benchmarks/results

lint: setup
	$(VENV)/bin/ruff check src tests benchmarks
	$(VENV)/bin/mypy

clean:
	rm -rf $(VENV) runs .pytest_cache

# Mutation testing ([tool.mutmut] in pyproject.toml; README "Mutation testing"). One worker, niced: the full run
# (~45 min on 2 shared cores) is not part of CI; mutate-gates is the gate subset (GATES in scripts/mutation.py,
# ~430 mutants, under 4 min cold), which .ci/run runs and which exits 1 on a surviving non-equivalent mutant.
MUTMUT_JOBS ?= 1
mutate: setup
	@test -x $(VENV)/bin/mutmut || $(PIP) install -q -r requirements-dev.txt
	nice -n 10 $(VENV)/bin/mutmut run --max-children $(MUTMUT_JOBS) $(MUTANTS)
	$(PY) scripts/mutation.py report

mutate-gates: setup
	@test -x $(VENV)/bin/mutmut || $(PIP) install -q -r requirements-dev.txt
	nice -n 10 $(PY) scripts/mutation.py gates --max-children $(MUTMUT_JOBS) --strict
