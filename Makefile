# Two commands for a new user: `make quickstart` (the main job) and `make test` (the tests).
# Each sets up .venv (Python 3.11) with the pinned dependencies when it is missing.
SHELL := /bin/bash
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
export PYTHONHASHSEED := 0
export MPLBACKEND := Agg

.PHONY: quickstart test pytest pytest-other-cpu lint format docs bench reproduce robustness results clean

$(STAMP): requirements.txt constraints.txt setup.cfg
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip==25.3
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	@touch $(STAMP)

quickstart: $(STAMP)
	$(PY) -m sb3_robust.quickstart

test: lint pytest pytest-other-cpu docs

# Two pytest workers, one per core of the CI machine; each test file runs whole in one worker (its module
# fixtures and its PostgreSQL study names stay its own). PYTEST_WORKERS=0 runs everything in this process.
PYTEST_WORKERS ?= 2
PYTEST := $(PY) -m pytest -q -n $(PYTEST_WORKERS) --dist loadfile

pytest: $(STAMP)
	$(PYTEST)

# The tests that compare against stored or seeded numbers, again under another CPU's kernels: numpy
# without its AVX2, FMA3 and AVX-512 routines and torch's default (non-AVX) ones. Whatever CPU runs it, this
# pass takes other SIMD paths than the machine that wrote the numbers, so a tolerance that holds only on
# that machine fails here (tests/test_shipped_models.py explains the tolerances).
OTHER_CPU := NPY_DISABLE_CPU_FEATURES="AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX \
	AVX512_CNL AVX512_ICL AVX512_SPR AVX2 FMA3" ATEN_CPU_CAPABILITY=default
pytest-other-cpu: $(STAMP)
	$(OTHER_CPU) $(PYTEST) -m cpu_sensitive

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

format: $(STAMP)
	$(VENV)/bin/ruff format .
	$(VENV)/bin/ruff check --fix .

docs: $(STAMP)
	$(VENV)/bin/sphinx-build -W --keep-going -q -b html docs docs/_build/html

bench: $(STAMP)
	$(PY) -m gym_quad_adv.speed

# The paper's comparison (docs/guide/results.md): every algorithm x seeds 1-5 on its own setting at one budget
# (RDDPG, RDPG and RARL on the default's game, the others on their recipe at 450 000 steps) as one resumable
# Optuna study, each final model shipped in trained_agents/<algo>/.
# make reproduce WORKERS=2; more options (--storage postgresql://..., a tiny grid) through REPRODUCE_ARGS.
# The models shipped in SHIPPED count as their grid points' trials, and each new one is shipped there;
# make reproduce SHIPPED= trains every grid point again and ships nothing.
# make reproduce SHIPPED=trained_agents/recipe REPRODUCE_ARGS=--recipe: the recipe's comparison
# (docs/studies/recipe_comparison.md; its tables are committed, its models are trained again).
WORKERS ?= 1
SHIPPED ?= trained_agents
REPRODUCE_ARGS ?=
reproduce: $(STAMP)
	$(PY) -m sb3_robust.reproduce --workers $(WORKERS) $(if $(SHIPPED),--reuse-shipped $(SHIPPED) --ship $(SHIPPED)) $(REPRODUCE_ARGS)

# The robustness studies (force sweep, fresh attacker at 0.2 N, L2 gain, mismatch; the fresh attacker at the
# training bound 0.1 N and at 0.05 N; the wind at 0.1 N) on the recipe's models' seed 1 and the controller,
# into trained_agents/robustness/; more options through ROBUSTNESS_ARGS (--seeds 1 2 3 4 5, --studies).
# The attackers train 10 000 steps, half the benchmark's default: the attacker's curve
# (python -m sb3_robust.evaluation.attack_curve, docs/studies/robustness.md) says where the attack stops
# improving.
ROBUSTNESS_ARGS ?= --attack-steps 10000
robustness: $(STAMP)
	$(PY) -m sb3_robust.robustness $(ROBUSTNESS_ARGS)

# Regenerates docs/guide/results.md and its figures from the stored study and the shipped models.
RESULTS_ARGS ?=
results: $(STAMP)
	$(PY) -m sb3_robust.results $(RESULTS_ARGS)

clean:
	rm -rf docs/_build .pytest_cache .ruff_cache
