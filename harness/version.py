"""The harness's version and those of its numerical dependencies (recorded in every summary)."""
from __future__ import annotations

__version__ = "0.1.0"


def versions() -> dict:
    """Versions of the harness and of its numerical dependencies."""
    import numpy
    import scipy
    import sympy

    return {"harness": __version__, "numpy": numpy.__version__, "scipy": scipy.__version__,
            "sympy": sympy.__version__}
