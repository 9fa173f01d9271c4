"""TransGrasp: safe grasps of transparent labware from one RGB-D frame.

Nothing runs at import time; every capability is a library call first and the
CLI (:mod:`transgrasp.cli`) is a thin layer over it.
"""

__version__ = "0.1.0"
__all__ = ["__version__"]
