"""ristool: hybrid beamforming experiments for RIS-empowered multi-hop terahertz links."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("ristool")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
