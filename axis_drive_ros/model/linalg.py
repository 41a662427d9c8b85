# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Matrix exponential and zero-order-hold discretisation, in numpy alone."""

import numpy as np


def balance(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Diagonal similarity ``d^-1 a d`` with row and column norms equalised.

    Powers-of-two scaling (Parlett and Reinsch, as LAPACK's gebal), so it is exact in
    floating point.  Returns ``(balanced, d)``.
    """
    b = np.array(a, dtype=float)
    n = b.shape[0]
    d = np.ones(n)
    mag = np.abs(b)
    for _ in range(100):
        converged = True
        for i in range(n):
            c = mag[:, i].sum() - mag[i, i]   # off-diagonal column and row 1-norms
            r = mag[i, :].sum() - mag[i, i]
            if c == 0.0 or r == 0.0:
                continue
            f = 2.0 ** np.round(np.log2(np.sqrt(r / c)))
            if f != 1.0 and (c * f + r / f) < 0.95 * (c + r):
                b[:, i] *= f
                b[i, :] /= f
                mag[:, i] *= f
                mag[i, :] /= f
                d[i] *= f
                converged = False
        if converged:
            break
    return b, d


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by balancing, scaling and squaring with a degree-18 Taylor series.

    Balancing first keeps the number of squarings (which amplify rounding) small for
    badly scaled matrices such as the drive's; after scaling ``||a|| <= 0.5`` the
    truncation error is below 0.5**19/19! ~ 1e-23.  The tests compare with scipy.
    """
    bal, d = balance(a)
    return _expm_taylor(bal) * d[:, None] / d[None, :]


def _expm_taylor(a: np.ndarray) -> np.ndarray:
    norm = np.linalg.norm(a, 1)
    squarings = max(0, int(np.ceil(np.log2(norm / 0.5)))) if norm > 0.5 else 0
    scaled = a / 2.0 ** squarings
    result = np.eye(a.shape[0])
    term = np.eye(a.shape[0])
    for n in range(1, 19):
        term = term @ scaled / n
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def zoh(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of ``x' = a x + b u`` for ``u`` held constant over ``h``.

    Returns ``(phi, gamma)`` with ``x(t + h) = phi x(t) + gamma u``.
    """
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a
    block[:n, n:] = b
    e = expm(block * h)
    return e[:n, :n], e[:n, n:]
