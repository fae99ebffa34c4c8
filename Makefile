# millbot: the two commands are `make reproduce` (main job) and `make test` (test suite).
SHELL := /bin/bash
PYTHON ?= python3.11
VENV := .venv
REQ_STAMP := $(VENV)/.requirements-$(shell sha1sum requirements.txt | cut -c1-12)
SRC_FILES := $(shell find src -name '*.py' -o -name 'package.xml' -o -name 'setup.cfg' -o -name '*.msg' -o -name CMakeLists.txt | sort)
BUILD_STAMP := ros2_ws/install/.millbot-built
ENV := source scripts/env.sh &&

.PHONY: venv deps build lint format test reproduce bench soak clean webviewer

venv: $(REQ_STAMP)

$(REQ_STAMP): requirements.txt
	@command -v $(PYTHON) >/dev/null || { echo "error: $(PYTHON) not found (millbot needs the machine's Python 3.11)"; exit 1; }
	rm -rf $(VENV)
	$(PYTHON) -m venv $(VENV)
	$(VENV)/bin/pip install --quiet --no-deps -r requirements.txt
	$(VENV)/bin/pip check >/dev/null || { $(VENV)/bin/pip check; exit 1; }
	touch $@

# Debian packages: LinuxCNC's G-code interpreter (the planner's default front end), CMake and a C++ compiler (the
# tf2_msgs interface package); installed when missing (root)
APT_PACKAGES := linuxcnc-uspace cmake g++

deps:
	@missing=$$(for p in $(APT_PACKAGES); do dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "ok installed" || echo $$p; done); \
	if [ -n "$$missing" ]; then \
		echo "installing $$missing (apt-get)"; \
		[ "$$(id -u)" = 0 ] || { echo "error: $$missing missing; run make as root or: sudo apt-get install $$missing"; exit 1; }; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing > /dev/null; \
	fi

build: deps $(BUILD_STAMP)

$(BUILD_STAMP): $(REQ_STAMP) $(SRC_FILES) $(shell find config -type f)
	cd ros2_ws && source ../scripts/env.sh && colcon --log-base log build --symlink-install --base-paths src --event-handlers console_direct- > build.log 2>&1 || { tail -40 build.log; exit 1; }
	$(ENV) python scripts/compile_kernels.py  # numba's first-call compilation once here, not in every node
	touch $@

lint: $(REQ_STAMP)  # ruff (pyproject.toml): pycodestyle, pyflakes, import order, lines <= 120; part of `make test`
	$(VENV)/bin/ruff check .

format: $(REQ_STAMP)  # reformat the tree (ruff format) and sort imports
	$(VENV)/bin/ruff format . && $(VENV)/bin/ruff check --select I --fix .

test: build lint
	$(ENV) python -m pytest -q test

reproduce: build
	$(ENV) python -m millbot_bringup.cli reproduce --out results

soak: build  # not part of test: fault + multi-host tests 20 times under a CPU burner, the whole pocket (scripts/soak.py)
	$(ENV) python scripts/soak.py $(SOAK_ARGS)

bench: build
	$(ENV) for b in bench/bench_*.py; do echo "== $$b"; python $$b || exit 1; done

webviewer:  # not part of deps/build: chromium (apt) and a pinned Foxglove Studio web build (npm) for test_webviewer.py
	bash scripts/install_webviewer.sh

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log results
