"""The linear solve a step kernel calls (``fns.solve(A, b, x) -> bool``), one per backend.

Both divide for one degree of freedom and call LAPACK's ``dgesv`` otherwise, **the same library's**:
numba's ``np.linalg.solve`` calls SciPy's LAPACK (``scipy.linalg.cython_lapack``), so the interpreted
form calls ``scipy.linalg.lapack.dgesv`` too.  numpy ships its own OpenBLAS build, whose kernels
round differently from SciPy's on some CPUs (seen on an AVX-512 machine: 66 of 1600 random SPD
systems of sizes 2-16 solved to other last bits), and the two backends would then not be each other's
bit-identical twins.  They differ in how a singular matrix is told: ``dgesv`` returns ``info > 0``
at an exactly zero pivot, which the interpreted form reads; numba's ``solve`` raises, which cannot be
caught in compiled code, so the compiled form first runs Gaussian elimination with partial pivoting
and calls ``A`` singular at an exactly zero (or non-finite) pivot, as ``dgesv`` does.
"""
from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


def _one_by_one(A, b, x) -> bool:
    a = A[0, 0]
    if a == 0.0 or not np.isfinite(a):
        return False
    x[0] = b[0] / a
    return True


def solve_interpreted(A, b, x) -> bool:
    """``x <- A^-1 b`` by SciPy's ``dgesv``; False if ``A`` is singular (an exactly zero pivot)."""
    if A.shape[0] == 1:
        return _one_by_one(A, b, x)
    _, _, s, info = lapack.dgesv(A, b)
    if info != 0:
        return False
    x[:] = s
    return True


def singular(A) -> bool:
    """True if Gaussian elimination with partial pivoting meets an exactly zero pivot (where
    ``numpy.linalg.solve`` raises ``LinAlgError``), or the matrix is not finite."""
    n = A.shape[0]
    M = A.copy()
    for j in range(n):
        p = j
        big = abs(M[j, j])
        for i in range(j + 1, n):
            if abs(M[i, j]) > big:
                big = abs(M[i, j])
                p = i
        if big == 0.0 or not np.isfinite(big):
            return True
        if p != j:
            for k in range(n):
                tmp = M[j, k]
                M[j, k] = M[p, k]
                M[p, k] = tmp
        for i in range(j + 1, n):
            f = M[i, j] / M[j, j]
            for k in range(j + 1, n):
                M[i, k] -= f * M[j, k]
    return False


def make_solve_compiled(jit):
    """The compiled form (``jit``: numba's decorator)."""
    one, sing = jit(_one_by_one), jit(singular)

    def solve(A, b, x):
        if A.shape[0] == 1:
            return one(A, b, x)
        if sing(A):
            return False
        s = np.linalg.solve(A, b)
        for i in range(x.shape[0]):  # element by element: a slice assignment costs ~0.5 s of JIT
            x[i] = s[i]
        return True
    return jit(solve)
