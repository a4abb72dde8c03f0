# Makefile: the entry points. `make demo` and `make test` set everything up first (a .venv with
# the package installed editable, its C extension built; the ARM cross compiler) on a fresh
# Debian machine too.

PY := .venv/bin/python
STAMP := .venv/.installed
# Reinstall (rebuilding protoswarm._native) whenever the C or the build description changes.
BUILD_INPUTS := pyproject.toml bindings/ffi_build.py bindings/build_backend.py \
	$(wildcard vm/*.c vm/*.h vm/*.def hal/*.h sim/engine/*.c sim/engine/*.h firmware_port/*.h firmware_port/emulator/*.c \
	firmware_port/emulator/*.h)
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: setup system test demo bench experiments fuzz clean

setup: system $(STAMP)

# System packages: Python with venv and headers, a C compiler, the ARM cross compiler, gcc's
# 32-bit multilib on x86-64 (tests/test_vm_portable.py builds the VM with -m32), and Chromium for
# the test that opens the rerun web viewer (tests/test_viewer_e2e.py).
system:
	@pkgs=""; \
	python3 -c 'import ensurepip, os, sysconfig, sys; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' 2>/dev/null \
		|| pkgs="$$pkgs python3 python3-venv python3-dev"; \
	command -v cc >/dev/null || pkgs="$$pkgs build-essential"; \
	command -v arm-none-eabi-gcc >/dev/null || pkgs="$$pkgs gcc-arm-none-eabi libnewlib-arm-none-eabi"; \
	[ -d /usr/lib/gcc/x86_64-linux-gnu/*/32 ] 2>/dev/null || { [ "$$(uname -m)" = x86_64 ] && pkgs="$$pkgs gcc-multilib"; }; \
	command -v chromium >/dev/null || pkgs="$$pkgs chromium"; \
	command -v clang >/dev/null || pkgs="$$pkgs clang"; \
	if [ -n "$$pkgs" ]; then \
		echo "installing:$$pkgs"; \
		$(SUDO) apt-get update && $(SUDO) env DEBIAN_FRONTEND=noninteractive apt-get install -y $$pkgs; \
	fi

$(STAMP): $(BUILD_INPUTS)
	test -x $(PY) || python3 -m venv .venv
	$(PY) -m pip install -q -e '.[dev]'
	touch $@

test: setup
	.venv/bin/ruff check .
	$(PY) -m pytest -q

demo: setup
	mkdir -p out
	.venv/bin/psc sim examples/dilate-leader.proto --robots 40 --layout random --comm-range 2 \
		--rounds 60 --seed 1 --json out/demo.json --rerun out/demo.rrd
	@echo "wrote out/demo.json and out/demo.rrd; see the run with: .venv/bin/psc view out/demo.rrd (add --web for a browser)"

# Every fuzzing harness (tests/fuzz/run.py; docs/reliability.md "Fuzzing") for FUZZ_SECONDS seconds
# each, one after the other; exit status 1 if any found a crash. Crash inputs and logs go to
# out/fuzz/NAME/, the growing corpora to build/fuzz/NAME/corpus. FUZZ_FLAGS="--only compile,psb" picks.
FUZZ_SECONDS ?= 120
fuzz: setup
	$(PY) tests/fuzz/run.py --seconds $(FUZZ_SECONDS) $(FUZZ_FLAGS)

# The simulator against the hand-written C loop at 1k..1M robots, then the VM alone, then the
# emulated SwarmBots beside native, then ten million robots (5 GB; docs/performance.md). The
# tables also go to out/bench.txt.
bench: setup
	mkdir -p out
	{ $(PY) benchmarks/bench_sim.py && $(PY) benchmarks/bench_vm.py && $(PY) benchmarks/bench_emulated.py && \
		$(PY) benchmarks/bench_big.py; } 2>&1 \
		| tee out/bench.txt

# The paper's experiments, one per figure and behaviour (docs/experiments.md): out/experiments/NAME/
# NAME.png, .csv, .json and .rrd each. EXPERIMENT=fig7 runs one; EXPERIMENT_FLAGS="--quick" the
# tests' small form, "--scheduler HOST:8786" on a Dask cluster.
EXPERIMENT ?= all
experiments: setup
	.venv/bin/psc experiment $(EXPERIMENT) --out out/experiments $(EXPERIMENT_FLAGS)

# Firmware images (ELF, raw binary, Intel HEX) of a program for both targets, with flash and RAM
# use printed (firmware_port/README.md). FIRMWARE_SRC picks the program.
FIRMWARE_SRC ?= examples/dilate-leader.proto
.PHONY: firmware
firmware: setup
	for t in swarmbot cortex-m0; do \
		.venv/bin/psc firmware build $(FIRMWARE_SRC) --target $$t -o out/firmware/$$t || exit 1; \
	done

clean:
	rm -rf .venv build out *.egg-info bindings/*.egg-info bindings/_native*.so .pytest_cache .ruff_cache
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
