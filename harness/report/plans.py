"""The report's own settings: the reference solver, the quick report's thinning, the mutation matrix.

What the report shows for each case is the case's plan (:meth:`harness.case.Case.report_plan`,
declared as ``report = dict(...)`` on the case): data that :mod:`harness.report.sections` turns into
figures and tables.  Step sizes [s].  The "too large" step ``h_bad`` is one at which RK4 is still
stable but visibly wrong (algorithmic damping of the fastest mode, ``C`` drifting), as the paper's
Fig. 3-4 (``h = 0.03`` s against ``0.005`` s).
"""
from __future__ import annotations

from ..settings import REPORT_REFERENCE as REFERENCE  # noqa: F401 (the report's tight runs)

#: step sizes of the quick report's convergence tables: the sweep's default list thinned to this many
QUICK_HS = 3
#: random trees of the mutation detection matrix (full, quick) and its seed
MUTATION_TREES = (8, 2)
MUTATION_SEED = 1
