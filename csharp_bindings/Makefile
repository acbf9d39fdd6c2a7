# C# build with Mono's mcs (C# 7). Called from the top-level Makefile; usable alone:
#   make -C csharp_bindings OUT=../build/csharp NATIVE_LIB_DIR=../build/native/lib test
OUT ?= ../build/csharp
NATIVE_LIB_DIR ?= ../build/native/lib
RESULTS ?= ../build/test-results
MCS ?= mcs
MCS_FLAGS = -langversion:7.2 -warnaserror+ -debug -nologo -optimize+

CORE_SRC := $(shell find Core -name '*.cs' | sort)
TEST_SRC := $(shell find Tests -name '*.cs' | sort)
LISTEN_SRC := $(shell find ../samples/csharp_listener -name '*.cs' | sort)

.PHONY: build test clean
build: $(OUT)/VRProp.dll $(OUT)/VRProp.Tests.dll $(OUT)/VRPropListen.exe

$(OUT)/VRProp.dll: $(CORE_SRC)
	@mkdir -p $(OUT)
	$(MCS) $(MCS_FLAGS) -target:library -out:$@ -doc:$(OUT)/VRProp.xml -nowarn:1591 $(CORE_SRC)

$(OUT)/VRProp.Tests.dll: $(TEST_SRC) $(OUT)/VRProp.dll
	$(MCS) $(MCS_FLAGS) -target:library -out:$@ -pkg:nunit -r:$(OUT)/VRProp.dll $(TEST_SRC)

# The console subscriber sample (samples/csharp_listener) on the same bindings.
$(OUT)/VRPropListen.exe: $(LISTEN_SRC) $(OUT)/VRProp.dll
	$(MCS) $(MCS_FLAGS) -target:exe -out:$@ -r:$(OUT)/VRProp.dll $(LISTEN_SRC)

# nunit-console writes NUnit 2.5 XML, which scripts/test_summary.py reads.
test: build
	@mkdir -p $(RESULTS)
	cd $(OUT) && LD_LIBRARY_PATH=$(abspath $(NATIVE_LIB_DIR)):$$LD_LIBRARY_PATH \
	  nunit-console -nologo -labels -xml=$(abspath $(RESULTS))/csharp.xml VRProp.Tests.dll

clean:
	rm -rf $(OUT)
