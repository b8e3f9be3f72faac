# `make bench` and `make test` set up everything they need on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
OUT ?= out
# The engines of bench, speed and sweep: all, or a list (make bench ENGINES=mujoco,pybullet).
ENGINES ?= all
# The robots of bench and sweep: all, or one or a list (make bench ROBOTS=bolt); the paper biped's
# previous defaults and the Python kernel are its own comparisons, bench runs them on it only.
ROBOTS ?= all
# A running Dask scheduler for make sweep (make cluster starts one here): tls://HOST:PORT, whose
# credentials are in CLUSTER_TLS; none, a local pool.
# SWEEP_FLAGS: more options of every sweep (make sweep SWEEP_FLAGS=--no-branch makes every run from t = 0).
SCHEDULER ?=
CLUSTER_TLS ?= .cluster
SWEEP := $(BIN)/wbos-bench sweep $(if $(SCHEDULER),--scheduler $(SCHEDULER)) $(if $(filter tls://%,$(SCHEDULER)),--tls $(CLUSTER_TLS)) $(SWEEP_FLAGS)
# make cluster: a scheduler on this port and this many single-threaded workers, speaking TLS with
# credentials made for them in CLUSTER_TLS, a folder only you can read.
PORT ?= 8786
WORKERS ?= 2
TLS := --tls-ca-file $(CLUSTER_TLS)/ca.pem --tls-cert $(CLUSTER_TLS)/ca.pem --tls-key $(CLUSTER_TLS)/key.pem

.PHONY: venv lint test bench speed sweep accuracy cluster view clean

KERNEL := core_controller/kernel
WHEELS := $(VENV)/wheels
# The paper's clamped sine and 400/40 on z_CoM, compared with the defaults (docs/design.md §4).
PREVIOUS := --set controller.com_gains.kp=400 --set controller.com_gains.kd=40 --set controller.swing.profile=paper --set controller.swing.step_delay=0
PIP := $(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt

# libtsid's wheel is retagged, not rebuilt (requirements/libtsid.txt says why).
# The compiled controller kernel is built against the environment's own Pinocchio (no build
# isolation), with a C++17 compiler and CMake; its build folder is kept, so a rebuild is incremental.
$(STAMP): pyproject.toml constraints.txt requirements/libtsid.txt $(KERNEL)/pyproject.toml $(KERNEL)/CMakeLists.txt $(wildcard $(KERNEL)/src/*)
	$(PYTHON) -m venv $(VENV)
	$(PIP) wheel
	rm -rf $(WHEELS) && $(BIN)/python -m pip download --quiet --disable-pip-version-check --no-deps --only-binary=:all: \
		--python-version 3.14 --implementation cp --abi cp314 --platform manylinux_2_28_$(shell uname -m) \
		--require-hashes -r requirements/libtsid.txt -d $(WHEELS)
	$(BIN)/wheel tags --remove --python-tag py3 --abi-tag none $(WHEELS)/libtsid-*.whl
	$(PIP) $(WHEELS)/libtsid-*.whl
	$(PIP) -e '.[test,build]'
	$(PIP) --no-build-isolation --no-deps ./$(KERNEL)
	touch $(STAMP)

venv: $(STAMP)

# Lint and types (pyproject.toml's [tool.ruff] and [tool.mypy]): every rule, the formatting, zero type errors.
lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

# Lint first, then the whole suite on every core (pytest-xdist); tests that share a costly module
# fixture carry one xdist_group, which loadgroup keeps on one worker (tests/conftest.py).
test: lint
	$(BIN)/python -m pytest -n auto --dist loadgroup

# Every robot x engine x scenario at the paper's durations (another robot's scenarios scaled to it);
# flat and swing_high again with PREVIOUS on the paper biped (the report's paper section shows both);
# the controller comparison (TSID against the compiled WBOS tick on every robot: 30 s flat, and the
# push; the Python tick on the paper biped); the cross-engine validation of every robot; the
# report, checked in headless Chromium (screenshots in OUT/report/screenshots/). A run that failed
# makes the exit status non-zero, after the report has said so.
bench: $(STAMP)
	status=0; $(BIN)/wbos-bench run --engine $(ENGINES) --robot $(ROBOTS) --scenario all --seed 0 --out $(OUT) || status=$$?; \
	$(BIN)/wbos-bench run --engine $(ENGINES) --scenario flat,swing_high --seed 0 --out $(OUT) $(PREVIOUS) || status=$$?; \
	$(BIN)/wbos-bench run --engine $(ENGINES) --robot $(ROBOTS) --scenario flat --duration 30 --controller all --seed 0 --out $(OUT) || status=$$?; \
	$(BIN)/wbos-bench run --engine $(ENGINES) --scenario flat --duration 30 --set controller.kernel=python --seed 0 --out $(OUT) || status=$$?; \
	$(BIN)/wbos-bench run --engine $(ENGINES) --robot $(ROBOTS) --scenario push --controller tsid --seed 0 --out $(OUT) || status=$$?; \
	$(BIN)/wbos-bench validate --engine $(ENGINES) --robot $(ROBOTS) --out $(OUT) && $(BIN)/wbos-bench report --check --out $(OUT) && exit $$status

# Where a tick's time goes, per engine in a process of its own: the engine stepping alone (a recorded
# torque sequence replayed), the bare loop (reads, compiled tick, steps: the least a Python loop
# costs), the closed loop with the compiled kernel, the Python one and the TSID law.
speed: $(STAMP)
	$(BIN)/wbos-bench speed --engine $(ENGINES) --duration 10

# Which engine is right (docs/design.md §9): conservation, drop and rest, local error, the engines
# against each other and the replay contracts, per engine, time step and setting; then the report.
accuracy: $(STAMP)
	$(BIN)/wbos-bench accuracy --engine $(ENGINES) --out $(OUT) && $(BIN)/wbos-bench report --out $(OUT)

# Where the controller stops coping: the push envelope for the paper's controller, for the option
# that widens it and, sideways at mid swing, for the TSID law; obstacle height (stepping in place,
# and walking at five box places), walking speed, noise level, time step; each engine's own
# settings one at a time, each on every robot of ROBOTS (the option's and the terrain's variants on the
# paper biped); the accuracy measurements; then the report, which shows every sweep in
# OUT/sweeps. A run that failed (an engine that diverged) is a row of its sweep: the other sweeps
# and the report still run, and the exit status is then non-zero.
sweep: $(STAMP)
	status=0; \
	$(SWEEP) push --engine $(ENGINES) --robot $(ROBOTS) --sweep-id reference --out $(OUT) || status=$$?; \
	$(SWEEP) push --engine $(ENGINES) --sweep-id hip-reach --set controller.planner.reach_origin=hip --out $(OUT) || status=$$?; \
	$(SWEEP) push --engine $(ENGINES) --robot $(ROBOTS) --sweep-id tsid --set controller.law=tsid --set sweep.directions=90,270 --set sweep.phases=0.5 --out $(OUT) || status=$$?; \
	$(SWEEP) obstacle --engine $(ENGINES) --robot $(ROBOTS) --out $(OUT) || status=$$?; \
	$(SWEEP) walk-obstacle --engine $(ENGINES) --robot $(ROBOTS) --sweep-id reference --out $(OUT) || status=$$?; \
	$(SWEEP) walk-obstacle --engine $(ENGINES) --sweep-id terrain --set controller.swing.step_down_speed=0.3 --out $(OUT) || status=$$?; \
	$(SWEEP) speed --engine $(ENGINES) --robot $(ROBOTS) --out $(OUT) || status=$$?; \
	$(SWEEP) noise --engine $(ENGINES) --robot $(ROBOTS) --out $(OUT) || status=$$?; \
	$(SWEEP) dt --engine $(ENGINES) --robot $(ROBOTS) --out $(OUT) || status=$$?; \
	$(SWEEP) settings --engine $(ENGINES) --robot $(ROBOTS) --out $(OUT) || status=$$?; \
	$(BIN)/wbos-bench accuracy --engine $(ENGINES) --out $(OUT) || status=$$?; \
	$(BIN)/wbos-bench report --out $(OUT) && exit $$status

# A Dask cluster on this machine, as on several (docs/design.md §6.1): a scheduler and WORKERS workers,
# each a process of one thread, until Ctrl-C; then, elsewhere, make sweep SCHEDULER=tls://127.0.0.1:PORT.
# A Dask peer runs what it is sent: the scheduler admits only those holding the credentials.
cluster: $(STAMP)
	$(BIN)/python -m experiments.processes.cluster $(CLUSTER_TLS)
	trap 'kill 0' INT TERM EXIT; export DASK_DISTRIBUTED__SCHEDULER__HTTP__ROUTES='[]' DASK_DISTRIBUTED__WORKER__HTTP__ROUTES='[]'; \
	$(BIN)/dask scheduler --protocol tls --host 127.0.0.1 --port $(PORT) --no-dashboard $(TLS) & \
	for i in $$(seq $(WORKERS)); do $(BIN)/dask worker tls://127.0.0.1:$(PORT) --nthreads 1 --no-dashboard $(TLS) --preload experiments.processes.cluster & done; \
	wait

# The recordings of the last bench in the Rerun viewer: one file per run, and per scenario one
# file with every engine overlaid (out/compare/).
view: $(STAMP)
	$(BIN)/wbos-bench record --compare $(OUT)
	$(BIN)/rerun $(OUT)/runs/*/recording.rrd $(OUT)/compare/*.rrd

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache
