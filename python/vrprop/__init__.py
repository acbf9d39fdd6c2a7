"""VRProp: track physical props (6-DoF pose + blend-shape weights) and drive their virtual twins."""
from importlib.metadata import PackageNotFoundError, version as _dist_version

try:
    __version__ = _dist_version("vrprop")
except PackageNotFoundError:  # running from a source tree that was never pip-installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
