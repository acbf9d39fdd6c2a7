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
SUITES  := native=native native-asan=native-asan rust=rust.log csharp=csharp.xml unity=unity.xml python=python.xml \
           e2e=e2e.xml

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

# One suite, then how long it took (its own build included, as the sanitized one's).
define timed_suite
	-@start=$$(date +%s); $(MAKE) --no-print-directory $(1); echo "== $(1): $$(( $$(date +%s) - start )) s"
endef

# Every suite runs even when an earlier one fails; the summary decides the exit status.
test: build
	@rm -rf $(RESULTS) && mkdir -p $(RESULTS)
	$(call timed_suite,test-native)
	$(call timed_suite,test-asan)
	$(call timed_suite,test-rust)
	$(call timed_suite,test-csharp)
	$(call timed_suite,test-python)
	$(call timed_suite,test-e2e)
	@echo "== summary"
	@python3 scripts/test_summary.py $(RESULTS) $(SUITES) | tee $(RESULTS)/summary.txt

# Each C++ suite runs as GTEST_SHARDS processes side by side (scripts/gtest_shards.sh): the sanitized
# run 105 -> 66 s here (its longest test, the clutter frames, is split one prop a test to even them out).
GTEST_SHARDS ?= 2

test-native:
	@rc=0; for t in $(NATIVE)/bin/*_tests; do \
	  bash scripts/gtest_shards.sh $$t $(abspath $(RESULTS))/native $(GTEST_SHARDS) || rc=1; done; exit $$rc

test-rust:
	@mkdir -p $(RESULTS)
	cargo test --release --locked --manifest-path native_plugin/zenoh_shim/Cargo.toml \
	  --target-dir $(BUILD)/cargo 2>&1 | tee $(RESULTS)/rust.log

test-csharp:
	@$(MAKE) --no-print-directory -C csharp_bindings test OUT=$(abspath $(BUILD))/csharp \
	  NATIVE_LIB_DIR=$(abspath $(NATIVE))/lib RESULTS=$(abspath $(RESULTS))

# The C++ suite again, linked with the library's objects built under AddressSanitizer +
# UndefinedBehaviorSanitizer (the tests' own objects are the release build's). A report aborts the run
# (no result: one failure); a leak found at exit comes after gtest's XML, so a failing exit status is
# recorded as a failure.
test-asan: bootstrap build-native
	@cmake --build $(NATIVE) --target vrprop_tests_sanitized
	@mkdir -p $(RESULTS)/native-asan
	@LSAN_OPTIONS=suppressions=$(abspath native_plugin/tests/lsan.supp) UBSAN_OPTIONS=print_stacktrace=1 \
	  bash scripts/gtest_shards.sh $(NATIVE)/bin/vrprop_tests_sanitized $(abspath $(RESULTS))/native-asan $(GTEST_SHARDS); \
	  rc=$$?; [ $$rc -eq 0 ] || { \
	  echo '<testsuite name="sanitizers" tests="1" failures="1"><testcase name="exit_status_'$$rc'"><failure/></testcase></testsuite>' \
	    > $(RESULTS)/native-asan/exit_status.xml; exit $$rc; }

test-python:
	$(PY) -m pytest python/tests -q -n 2 --junitxml=$(RESULTS)/python.xml

# Two workers (each test on its own ports): 216 -> 114 s here.
test-e2e:
	$(PY) -m pytest tests -q -n 2 --junitxml=$(RESULTS)/e2e.xml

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
