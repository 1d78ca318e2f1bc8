"""nighttrack: plug-and-play nighttime UAV tracking.

The chain, on the template and search crops of a Siamese tracker: low-light enhancer -> denoiser
(CGDenoiser) -> tracker. Frames are BGR uint8 (as OpenCV reads them); boxes are (x, y, w, h) in pixels,
0-based; stages map N x 3 x H x W float RGB in [0, 1] to the same.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("nighttrack")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
