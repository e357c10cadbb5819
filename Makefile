# Two entry points for a fresh machine: `make demo` and `make test`.
# Both create .venv and install what they need on their own.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
SYSDEPS := $(VENV)/.system-deps

.PHONY: demo test bench mutation clean syn firmware-host firmware-targets

# Debian packages (HDL tools, ARM toolchain, QEMU, clang) for the firmware and FPGA suites.
$(SYSDEPS): scripts/install-system-deps.sh
	bash scripts/install-system-deps.sh
	mkdir -p $(VENV) && touch $(SYSDEPS)

$(STAMP): pyproject.toml $(SYSDEPS)
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[dev]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/mract reproduce --out reports/

test: $(STAMP)
	$(PY) -m pytest -q

# C fixed-point library: host build + CTest, then the same under ASan + UBSan (clang).
# `make test` runs these too, through tests/firmware/test_fx_host.py.
firmware-host:
	cmake -S firmware -B build/firmware/host -DCMAKE_BUILD_TYPE=Release && cmake --build build/firmware/host -j 2
	ctest --test-dir build/firmware/host --output-on-failure
	CC=clang cmake -S firmware -B build/firmware/asan -DMRACT_FX_SANITIZE=ON && cmake --build build/firmware/asan -j 2
	ctest --test-dir build/firmware/asan --output-on-failure

# sim_throughput last: its JSON (realtime factors, speed-up vs solve_ivp) closes the output
bench: $(STAMP)
	$(PY) benchmarks/design_throughput.py
	$(PY) benchmarks/monte_carlo.py
	$(PY) benchmarks/arm_throughput.py
	$(PY) benchmarks/sim_throughput.py

# mutation testing of the clutch law, the joint mechanics and the kernel's joint step (docs/testing.md),
# then the kernel's once more with the JIT on (fastmath), then the firmware's C sources;
# minutes, so not part of `make test`
mutation: $(STAMP)
	$(PY) scripts/mutation.py
	$(PY) scripts/mutation.py --jit
	$(PY) scripts/mutation.py --target c

# ARM images (STM32F407, QEMU netduinoplus2), the application's host test and the protocol fuzzer;
# `make test` builds and runs them through tests/firmware_targets and tests/device.
firmware-targets:
	$(MAKE) -C firmware/targets BUILD=$(CURDIR)/build/targets stm32f4 qemu host-test hal-test
	$(MAKE) -C firmware/fuzz BUILD=$(CURDIR)/build/targets all

clean:
	rm -rf $(VENV) reports build src/*.egg-info

# FPGA synthesis report (yosys for the XC3S500E, nextpnr-ice40 timing proxy): hdl/syn/report.json
syn: $(STAMP)
	$(PY) -m mract.fpga.synth
	$(PY) -m mract.fpga.verify
