# C# build with Mono's mcs (C# 7). Called from the top-level Makefile; usable alone:
#   make -C csharp_bindings OUT=../build/csharp NATIVE_LIB_DIR=../build/native/lib test
OUT ?= ../build/csharp
NATIVE_LIB_DIR ?= ../build/native/lib
RESULTS ?= ../build/test-results
MCS ?= mcs
MCS_FLAGS = -langversion:7.2 -warnaserror+ -debug -nologo -optimize+

CORE_SRC := $(shell find Core -name '*.cs' | sort)
TEST_SUPPORT_SRC := $(shell find TestSupport -name '*.cs' | sort)
TEST_SRC := $(shell find Tests -name '*.cs' | sort) $(TEST_SUPPORT_SRC)
LISTEN_SRC := $(shell find ../samples/csharp_listener -name '*.cs' | sort)
MESHES_SRC := $(shell find ../samples/csharp_subscriber -name '*.cs' | sort)

# The Unity package's C#, compiled against a test-only stand-in of the UnityEngine/UnityEditor API it
# uses (unity/stub, never shipped), as Unity compiles it: Runtime holds the Core sources.
PKG := unity/com.vrprop.sdk
UNITY_OUT := $(OUT)/unity
STUB_ENGINE_SRC := unity/stub/UnityEngine.cs
STUB_EDITOR_SRC := unity/stub/UnityEditor.cs
RUNTIME_SRC := $(CORE_SRC) $(shell find $(PKG)/Runtime -name '*.cs' | sort)
EDITOR_SRC := $(shell find $(PKG)/Editor -name '*.cs' | sort)
SAMPLE_SRC := $(shell find '$(PKG)/Samples~/PropsDemo' -maxdepth 1 -name '*.cs' | sort)
SAMPLE_EDITOR_SRC := $(shell find '$(PKG)/Samples~/PropsDemo/Editor' -name '*.cs' | sort)
UNITY_TEST_SRC := $(shell find unity/Tests -name '*.cs' | sort) $(TEST_SUPPORT_SRC)
UNITY_DLLS := $(UNITY_OUT)/UnityEngine.dll $(UNITY_OUT)/UnityEditor.dll $(UNITY_OUT)/VRProp.Runtime.dll \
  $(UNITY_OUT)/VRProp.Editor.dll $(UNITY_OUT)/VRProp.Samples.PropsDemo.dll $(UNITY_OUT)/VRProp.Samples.PropsDemo.Editor.dll \
  $(UNITY_OUT)/VRProp.Unity.Tests.dll

.PHONY: build test clean
build: $(OUT)/VRProp.dll $(OUT)/VRProp.Tests.dll $(OUT)/VRPropListen.exe $(OUT)/VRPropMeshes.exe $(UNITY_DLLS)

$(OUT)/VRProp.dll: $(CORE_SRC)
	@mkdir -p $(OUT)
	$(MCS) $(MCS_FLAGS) -target:library -out:$@ -doc:$(OUT)/VRProp.xml -nowarn:1591 $(CORE_SRC)

$(OUT)/VRProp.Tests.dll: $(TEST_SRC) $(OUT)/VRProp.dll
	$(MCS) $(MCS_FLAGS) -target:library -out:$@ -pkg:nunit -r:$(OUT)/VRProp.dll $(TEST_SRC)

# The console subscriber sample (samples/csharp_listener) on the same bindings.
$(OUT)/VRPropListen.exe: $(LISTEN_SRC) $(OUT)/VRProp.dll
	$(MCS) $(MCS_FLAGS) -target:exe -out:$@ -r:$(OUT)/VRProp.dll $(LISTEN_SRC)

# The headless mesh sample (samples/csharp_subscriber): states applied to each bundle's mesh on the CPU.
$(OUT)/VRPropMeshes.exe: $(MESHES_SRC) $(OUT)/VRProp.dll
	$(MCS) $(MCS_FLAGS) -target:exe -out:$@ -r:$(OUT)/VRProp.dll $(MESHES_SRC)

$(UNITY_OUT)/UnityEngine.dll: $(STUB_ENGINE_SRC)
	@mkdir -p $(UNITY_OUT)
	$(MCS) $(MCS_FLAGS) -target:library -out:$@ $(STUB_ENGINE_SRC)

$(UNITY_OUT)/UnityEditor.dll: $(STUB_EDITOR_SRC) $(UNITY_OUT)/UnityEngine.dll
	$(MCS) $(MCS_FLAGS) -target:library -out:$@ -r:$(UNITY_OUT)/UnityEngine.dll $(STUB_EDITOR_SRC)

$(UNITY_OUT)/VRProp.Runtime.dll: $(RUNTIME_SRC) $(UNITY_OUT)/UnityEngine.dll
	$(MCS) $(MCS_FLAGS) -target:library -out:$@ -doc:$(UNITY_OUT)/VRProp.Runtime.xml -nowarn:1591 -r:$(UNITY_OUT)/UnityEngine.dll $(RUNTIME_SRC)

$(UNITY_OUT)/VRProp.Editor.dll: $(EDITOR_SRC) $(UNITY_OUT)/VRProp.Runtime.dll $(UNITY_OUT)/UnityEditor.dll
	$(MCS) $(MCS_FLAGS) -target:library -out:$@ -r:$(UNITY_OUT)/UnityEngine.dll -r:$(UNITY_OUT)/UnityEditor.dll \
	  -r:$(UNITY_OUT)/VRProp.Runtime.dll $(EDITOR_SRC)

$(UNITY_OUT)/VRProp.Samples.PropsDemo.dll: $(SAMPLE_SRC) $(UNITY_OUT)/VRProp.Runtime.dll
	$(MCS) $(MCS_FLAGS) -target:library -out:$@ -r:$(UNITY_OUT)/UnityEngine.dll -r:$(UNITY_OUT)/VRProp.Runtime.dll $(SAMPLE_SRC)

$(UNITY_OUT)/VRProp.Samples.PropsDemo.Editor.dll: $(SAMPLE_EDITOR_SRC) $(UNITY_OUT)/VRProp.Samples.PropsDemo.dll $(UNITY_OUT)/UnityEditor.dll
	$(MCS) $(MCS_FLAGS) -target:library -out:$@ -r:$(UNITY_OUT)/UnityEngine.dll -r:$(UNITY_OUT)/UnityEditor.dll \
	  -r:$(UNITY_OUT)/VRProp.Runtime.dll -r:$(UNITY_OUT)/VRProp.Samples.PropsDemo.dll $(SAMPLE_EDITOR_SRC)

$(UNITY_OUT)/VRProp.Unity.Tests.dll: $(UNITY_TEST_SRC) $(UNITY_OUT)/VRProp.Runtime.dll
	$(MCS) $(MCS_FLAGS) -target:library -out:$@ -pkg:nunit -r:$(UNITY_OUT)/UnityEngine.dll -r:$(UNITY_OUT)/VRProp.Runtime.dll $(UNITY_TEST_SRC)

# nunit-console writes NUnit 2.5 XML, which scripts/test_summary.py reads.
test: build
	@mkdir -p $(RESULTS)
	@rc=0; export LD_LIBRARY_PATH=$(abspath $(NATIVE_LIB_DIR)):$$LD_LIBRARY_PATH; \
	  (cd $(OUT) && nunit-console -nologo -labels -xml=$(abspath $(RESULTS))/csharp.xml VRProp.Tests.dll) || rc=1; \
	  (cd $(UNITY_OUT) && nunit-console -nologo -labels -xml=$(abspath $(RESULTS))/unity.xml VRProp.Unity.Tests.dll) || rc=1; \
	  exit $$rc

clean:
	rm -rf $(OUT)
