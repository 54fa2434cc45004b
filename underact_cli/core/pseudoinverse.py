"""The Tikhonov-regularised right pseudoinverse (paper eq. 10 and 15).

    S_mu^+ = S^T (S S^T + mu^2 I)^{-1}

``v = S_mu^+ b`` minimises ``||S v - b||^2 + mu^2 ||v||^2``; as ``mu -> 0`` it
tends to the minimum-norm solution of ``S v = b`` (the right pseudoinverse of
eq. 9 when ``S`` has full row rank). The extended-linearisation gains
(eq. 9-10, ``mu = mu_EL``), the Levenberg-Marquardt steps of NO (eq. 15,
``mu = mu_NO``) and of the feedforward planner all use this one function; its
compiled twin is :func:`underact_cli.core.kernels.regularized_solve`, tested
against it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def regularized_solve(S: Array, b: Array, mu: float) -> Array:
    """``S_mu^+ b = S^T (S S^T + mu^2 I)^{-1} b`` (eq. 10, 15).

    Parameters
    ----------
    S : ndarray, shape (p, q)
        The Jacobian (``p`` state components, ``q`` inputs).
    b : ndarray, shape (p,) or (p, k)
        Right-hand side(s).
    mu : float
        Tikhonov parameter ``mu >= 0``.

    Returns
    -------
    ndarray, shape (q,) or (q, k)
    """
    return S.T @ np.linalg.solve(S @ S.T + mu**2 * np.eye(S.shape[0]), b)
