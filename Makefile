# VRProp SDK — the one entry point. Every target is a thin call into a per-language build file:
# native_plugin/CMakeLists.txt (C++ + the Rust shim through cargo), csharp_bindings/Makefile (mcs),
# python/pyproject.toml (pip), scripts/bootstrap/ (set-up).
SHELL := /bin/bash
export PATH := $(HOME)/.cargo/bin:$(PATH)
.SHELLFLAGS := -o pipefail -c
.DEFAULT_GOAL := help

BUILD   := build
NATIVE  := $(BUILD)/native
RESULTS := $(BUILD)/test-results
PY      := .venv/bin/python
CMAKE_BUILD_TYPE ?= RelWithDebInfo
CMAKE_ARGS ?=
SUITES  := native=native rust=rust.log csharp=csharp.xml unity=unity.xml python=python.xml e2e=e2e.xml

.PHONY: help bootstrap build build-native build-csharp test test-native test-rust test-csharp \
        test-python test-e2e test-asan demo bench fuzz unity-package clean distclean

help:
	@echo "make demo    set up, build, and run the headless sample"
	@echo "make test    set up, build, and run every test suite (one summary line at the end)"
	@echo "make build | bench | fuzz | unity-package | clean | distclean"
	@echo "make test-native | test-rust | test-csharp | test-python | test-e2e   (one suite)"
	@echo "make test-asan   (the C++ suite under ASan/UBSan)"

bootstrap:
	@bash scripts/bootstrap/all.sh

build: bootstrap build-native build-csharp

build-native:
	@if [ ! -f $(NATIVE)/build.ninja ] || [ -n "$(CMAKE_ARGS)" ]; then \
	  cmake -S native_plugin -B $(NATIVE) -G Ninja -DCMAKE_BUILD_TYPE=$(CMAKE_BUILD_TYPE) $(CMAKE_ARGS); fi
	@cmake --build $(NATIVE)

build-csharp: build-native
	@$(MAKE) --no-print-directory -C csharp_bindings build OUT=$(abspath $(BUILD))/csharp

# Every suite runs even when an earlier one fails; the summary decides the exit status.
test: build
	@rm -rf $(RESULTS) && mkdir -p $(RESULTS)
	-@$(MAKE) --no-print-directory test-native
	-@$(MAKE) --no-print-directory test-rust
	-@$(MAKE) --no-print-directory test-csharp
	-@$(MAKE) --no-print-directory test-python
	-@$(MAKE) --no-print-directory test-e2e
	@echo "== summary"
	@python3 scripts/test_summary.py $(RESULTS) $(SUITES) | tee $(RESULTS)/summary.txt

test-native:
	@mkdir -p $(RESULTS)/native
	@rc=0; for t in $(NATIVE)/bin/*_tests; do \
	  GTEST_OUTPUT=xml:$(abspath $(RESULTS))/native/ $$t || rc=1; done; exit $$rc

test-rust:
	@mkdir -p $(RESULTS)
	cargo test --release --locked --manifest-path native_plugin/zenoh_shim/Cargo.toml \
	  --target-dir $(BUILD)/cargo 2>&1 | tee $(RESULTS)/rust.log

test-csharp:
	@$(MAKE) --no-print-directory -C csharp_bindings test OUT=$(abspath $(BUILD))/csharp \
	  NATIVE_LIB_DIR=$(abspath $(NATIVE))/lib RESULTS=$(abspath $(RESULTS))

# The C++ suite under AddressSanitizer + UndefinedBehaviorSanitizer, in its own build folder.
test-asan: bootstrap
	@[ -f $(BUILD)/native-asan/build.ninja ] || cmake -S native_plugin -B $(BUILD)/native-asan -G Ninja \
	  -DCMAKE_BUILD_TYPE=Debug -DVRP_SANITIZE=ON
	@cmake --build $(BUILD)/native-asan
	$(BUILD)/native-asan/bin/vrprop_tests

test-python:
	$(PY) -m pytest python/tests -q -n 2 --junitxml=$(RESULTS)/python.xml

test-e2e:
	$(PY) -m pytest tests -q --junitxml=$(RESULTS)/e2e.xml

# The Unity package (UPM): build/unity/com.vrprop.sdk/ and its .tgz (csharp_bindings/unity/README.md).
unity-package: build
	@python3 scripts/unity_package.py --out $(BUILD)/unity --native-lib-dir $(NATIVE)/lib

demo: build
	@bash samples/demo.sh

# Speed targets are checked here, never by timed unit tests. Results: build/bench/*.{json,md}.
bench: build
	$(PY) tests/bench/transport_bench.py --out $(BUILD)/bench
	$(PY) tests/bench/render_bench.py --out $(BUILD)/bench
	$(PY) tests/bench/network_bench.py --out $(BUILD)/bench
	$(PY) tests/bench/tracking_bench.py --out $(BUILD)/bench
	$(PY) tests/bench/latency_bench.py --out $(BUILD)/bench
	$(PY) tests/bench/soak_bench.py --out $(BUILD)/bench

# The decoders' mutation fuzzers with far more inputs than CI's (FUZZ_ITERATIONS each).
FUZZ_ITERATIONS ?= 2000000
fuzz: build
	VRP_FUZZ_ITERATIONS=$(FUZZ_ITERATIONS) $(NATIVE)/bin/vrprop_tests --gtest_filter='ProtocolFuzz*'
	VRP_FUZZ_ITERATIONS=$(FUZZ_ITERATIONS) $(PY) -m pytest python/tests/test_protocol_fuzz.py -q
	cd $(BUILD)/csharp && VRP_FUZZ_ITERATIONS=$(FUZZ_ITERATIONS) nunit-console -nologo -run=VRProp.Tests.ProtocolFuzzTests VRProp.Tests.dll

clean:
	rm -rf $(BUILD)

# Also forgets the venv and the fetched third-party files (they are re-fetched on the next run).
distclean: clean
	rm -rf .venv .deps
