# Two entry points: `make demo` and `make test`. Both create or reuse .venv (Python 3.11, pinned lock).
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
RESULTS ?= results

# the project's own modules are compiled to bytecode once, not in each of the hundreds of node processes a run
# or the suite starts (some environments set this variable)
unexport PYTHONDONTWRITEBYTECODE

.PHONY: demo test lint docs js-deps collect mutants venv kernels bench bench-auth bench-hil bench-live bench-bags bench-thruster bench-sensors bench-modbus bench-exact bench-sweep bench-cpu bench-cpu-profile bench-msg sweep-demo soak clean

venv: $(STAMP)

ROS_PKGS := riser_msgs_py riser_plant riser_controller

# The locks and the editable packages are installed by uv (pinned in the lock itself; it downloads in parallel:
# ~10 s on a fresh machine where pip takes ~30 s). Where uv cannot be installed or fails, pip installs the same.
# $(call install,VENV_BIN,ARGUMENTS): the one place that chooses between them.
UV_PIN := $(shell grep '^uv==' requirements.lock)
# pip itself is upgraded (to the pinned PIP_PIN) only where it installs the lock: the venv's own pip installs uv.
PIP_PIN := pip==26.3
define install
	{ { test -x $(1)/uv || $(1)/python -m pip install --quiet --disable-pip-version-check "$(UV_PIN)"; } && $(1)/uv pip install --python $(1)/python --quiet $(2); } \
		|| { echo "make: uv could not install $(2); pip installs it" >&2; $(1)/python -m pip install --quiet "$(PIP_PIN)" \
		&& $(1)/python -m pip install --quiet --no-compile $(2); }
endef

$(STAMP): requirements.lock pyproject.toml $(foreach p,$(ROS_PKGS),$(p)/setup.py)
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "make: $(PYTHON) not found; set PYTHON=/path/to/python3.11" >&2; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(call install,$(BIN),-r requirements.lock)
	$(call install,$(BIN),--no-deps --no-build-isolation -e . $(foreach p,$(ROS_PKGS),-e $(p)))
	touch $(STAMP)

# the npm packages of the live-view test's Foxglove client (tests/js/package-lock.json), installed with npm ci
JS_DEPS := $(VENV)/js/.lock

$(JS_DEPS): tests/js/package.json tests/js/package-lock.json $(STAMP)
	@command -v npm >/dev/null 2>&1 || { echo "make: npm not found; the live-view test needs Node.js and npm" >&2; exit 1; }
	mkdir -p $(VENV)/js
	cp tests/js/package.json tests/js/package-lock.json $(VENV)/js/
	cd $(VENV)/js && npm ci --ignore-scripts --no-audit --no-fund --cache .npm
	cp tests/js/package-lock.json $(JS_DEPS)

js-deps: $(JS_DEPS)

# the suite collected once during the set-up: pytest writes every test module's assertion-rewritten bytecode
# (and Python that of the modules they import: the install skips byte-compiling, so what is imported is
# compiled here and by the other set-up parts, once), which each of the suite's five pytest processes would
# otherwise redo (6.2 s of CPU per process to collect, 2.8 s from the cache)
collect: $(STAMP)
	$(BIN)/python -m pytest --collect-only -q > $(VENV)/collect.log || { cat $(VENV)/collect.log; exit 1; }

# the numba kernels compiled once into their on-disk cache, again only when a source of the core changed
KERNELS := $(VENV)/.kernels
CORE_SOURCES := $(shell find src/riser_core -name '*.py')

kernels: $(KERNELS)

$(KERNELS): $(STAMP) $(CORE_SOURCES)
	$(BIN)/python -m riser_core.compile_all
	touch $(KERNELS)

# ROS 2 traffic of the demo stays on this machine
DEMO_ROS_ENV := ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-77} ROS_LOG_DIR=$(CURDIR)/$(RESULTS)/roslog

demo: $(KERNELS)
	$(BIN)/riser-sim compare --duration 100 --out $(RESULTS)/compare --force
	rm -rf $(RESULTS)/hil_lockstep/bag
	$(DEMO_ROS_ENV) $(BIN)/riser-hil --mode lockstep --controller adaptive_inverse_sd --control-period 0.001 \
		--duration 100 --out $(RESULTS)/hil_lockstep --force --record $(RESULTS)/hil_lockstep/bag
	$(BIN)/riser-bag info $(RESULTS)/hil_lockstep/bag
	@echo
	@echo "Demo results:"
	@echo "  $(RESULTS)/compare/metrics.md        headless comparison of every controller (also metrics.json)"
	@echo "  $(RESULTS)/compare/comparison.png    tip offset and applied thrust of every controller"
	@echo "  $(RESULTS)/compare/<controller>/     trace.csv, summary.json, field.npz and the paper-style figures"
	@echo "  $(RESULTS)/hil_lockstep/             the same outputs from the three-process ROS 2 graph at 1 kHz"
	@echo "                                       (lockstep; params.yaml, logs/ of each node)"
	@echo "  $(RESULTS)/hil_lockstep/bag/         the run recorded as a rosbag2 MCAP bag (Foxglove: bags/README.md)"

# ruff over everything; mypy over the whole core and the typed parts of the ROS packages (the assembler, Modbus)
LINT_PATHS := src riser_plant riser_controller riser_msgs_py tests bench docs
MYPY_MODULES := src/riser_core riser_plant/riser_plant/assemble.py riser_plant/riser_plant/drivers/modbus/register_map.py \
	riser_plant/riser_plant/drivers/modbus/link.py riser_plant/riser_plant/drivers/modbus/emulator.py \
	riser_plant/riser_plant/drivers/modbus/bringup.py riser_msgs_py/riser_msgs_py/command_auth.py \
	riser_plant/riser_plant/bringup/forked.py riser_plant/riser_plant/bringup/warden.py

lint: $(STAMP)
	$(BIN)/ruff check $(LINT_PATHS)
	$(BIN)/mypy $(MYPY_MODULES)

# The set-up first, its independent parts at once (lint, docs, kernels and the live-view test's npm client, once
# the venv exists; -O keeps each part's output together). Then four workers on two cores: most ROS tests wait
# on processes, discovery and realtime runs, so two workers leave a third of the CPU idle; each test file on one
# worker (a file's ROS domains are its own), the longest files first (tests/conftest.py). Then the realtime
# runs marked `timing` one at a time, on a machine nothing else of the suite loads. Every test has a time limit
# (pyproject: timeout); the 15 slowest are listed.
PYTEST_WORKERS ?= 4
test:
	$(MAKE) --no-print-directory -j4 -O lint docs kernels js-deps collect
	$(BIN)/python -m pytest -q -n $(PYTEST_WORKERS) --dist loadfile --durations=15 -m "not timing"
	$(BIN)/python -m pytest -q -m timing

bench: $(STAMP)
	$(BIN)/python bench/headless.py

# plant a curated set of bugs one at a time and report which the fast tests catch (about 20 min on 2 cores)
mutants: $(STAMP)
	$(BIN)/python bench/mutants.py

# stability boundary, goal table and every controller under the thruster limits (1-3 min)
bench-thruster: $(STAMP)
	nice -n 10 $(BIN)/python bench/thruster.py --out $(RESULTS)/thruster

# real sensors and the Kalman estimator: goal table (sensor level x estimator x B x compensate), cost, figure (10-20 min)
bench-sensors: $(KERNELS)
	nice -n 10 $(BIN)/python bench/sensors.py --out $(RESULTS)/sensors

# the exact sampled-data integrator against fd: real-time factors, agreement, cost against N (2-4 min)
bench-exact: $(STAMP)
	nice -n 10 $(BIN)/python bench/exact.py

# cases per minute of riser-sim sweep with 1 worker and every core, per integrator (2-4 min)
bench-sweep: $(STAMP)
	nice -n 10 $(BIN)/python bench/sweep.py

# robustness sweep of adaptive_inverse_hil on thruster.yaml, 25 cases of 300 s (1-2 min on 2 cores);
# a second run resumes (nothing to do); rm -rf $(RESULTS)/sweep_demo to compute it again
sweep-demo: $(KERNELS)
	$(BIN)/riser-sim sweep src/riser_core/config/sweeps/demo.yaml --out $(RESULTS)/sweep_demo
	@echo "table: $(RESULTS)/sweep_demo/summary.md  figure: $(RESULTS)/sweep_demo/sweep.png  rows: cases.csv, cases.jsonl"

# sign + verify per command of the command authentication (riser_msgs_py.command_auth), against 20 us (seconds)
bench-auth: $(STAMP)
	$(BIN)/python bench/command_auth.py

bench-hil: $(STAMP)
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST $(BIN)/python bench/hil.py

# modbus_thruster command-to-feedback latency and late samples at 100 Hz and 1 kHz, 60 s each (~3 min);
# shorter: make bench-modbus MODBUS_ARGS="--duration 10"
bench-modbus: $(STAMP)
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST $(BIN)/python bench/modbus.py --baseline --out $(RESULTS)/modbus $(MODBUS_ARGS)

# realtime late samples and the rig's CPU per sample at 100 Hz and 1 kHz composed, without and with riser-live
# and a Foxglove client (~10 min)
bench-live: $(STAMP) $(JS_DEPS)
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST $(BIN)/python bench/realtime.py --seconds 30 --repeats 2 \
		--variants base live client composed1k live1k client1k layout1k

# CPU per control sample of every process, per configuration (three-process, composed, Modbus; 100 Hz and 1 kHz;
# recorder off and on), start-up excluded; about 10 min. CPU_ARGS="--quick" for a short one, "--check" against
# bench/cpu_baseline.json, "--write-baseline" to renew it, "--only 100hz --repeat 3" for medians of a subset
bench-cpu: $(KERNELS)
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST $(BIN)/python bench/cpu.py $(CPU_ARGS)

# what one message hop and one wake-up cost this machine: the floor under the CPU per sample (docs/cpu.md)
bench-msg: $(STAMP)
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST $(BIN)/python bench/msg_cost.py $(MSG_ARGS)

# the top CPU consumers of each node of one configuration, sampled with py-spy (PROFILE_ARGS="--config composed-100hz")
bench-cpu-profile: $(KERNELS)
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST $(BIN)/python bench/cpu_profile.py $(PROFILE_ARGS)

bench-bags: $(STAMP)
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST $(BIN)/python bench/bags.py

# 10-min realtime runs at 100 Hz and 1 kHz with the recorder: CPU, memory growth per process, bag size
# (about 25 min; SOAK_ARGS="--minutes 2" for a short one)
soak: $(STAMP)
	ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST $(BIN)/python bench/soak.py --out $(RESULTS)/soak $(SOAK_ARGS)

clean:
	rm -rf $(RESULTS) build install log docs/_build docs/_generated

# The docs site (Sphinx + MyST) into docs/_build/html, warnings are errors. Sphinx runs in .venv-docs from its own
# lock (docs/requirements.lock); the reference pages are generated first by docs/generate.py in .venv (it imports
# the product: the CLI parsers, the registry, the parameters, the topic contract).
DOCS_VENV := .venv-docs
DOCS_STAMP := $(DOCS_VENV)/.installed

$(DOCS_STAMP): docs/requirements.lock
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "make: $(PYTHON) not found; set PYTHON=/path/to/python3.11" >&2; exit 1; }
	test -x $(DOCS_VENV)/bin/python || $(PYTHON) -m venv $(DOCS_VENV)
	$(call install,$(DOCS_VENV)/bin,-r docs/requirements.lock)
	touch $(DOCS_STAMP)

docs: $(STAMP) $(DOCS_STAMP)
	$(BIN)/python docs/generate.py docs/_generated
	$(DOCS_VENV)/bin/sphinx-build -q -W --keep-going -b html docs docs/_build/html
	@echo "docs: docs/_build/html/index.html"
