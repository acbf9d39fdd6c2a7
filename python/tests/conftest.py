# Tests render (Mesa's LLVM) and train (torch's triton, another LLVM) in one process: triton must
# load first, or loading it later crashes (see vrprop/synth/gl.py).
import torch._dynamo  # noqa: F401
