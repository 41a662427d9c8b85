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


def _sum8(x: np.ndarray) -> np.ndarray:
    """``x.sum(axis=-1)`` for 8 values, in numpy's pairwise order (as ``.sum()`` of 8)."""
    return (((x[..., 0] + x[..., 1]) + (x[..., 2] + x[..., 3]))
            + ((x[..., 4] + x[..., 5]) + (x[..., 6] + x[..., 7])))


def balance_stack(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`balance` of every matrix of a stack ``(K, 8, 8)``, the same bits as one by one.

    Each sweep is :func:`balance`'s for every matrix at once, a matrix's column and row
    scaled where its own test says so; a matrix already converged is left as it is by a
    further sweep (the sweep is deterministic), so sweeping until all have converged
    gives each matrix its own result.
    """
    b = np.array(a, dtype=float)
    count, n = b.shape[0], b.shape[1]
    if n != 8:
        raise ValueError('balance_stack: 8 x 8 matrices only (the pairwise sum of 8)')
    d = np.ones((count, n))
    mag = np.abs(b)
    for _ in range(100):
        converged = True
        for i in range(n):
            diagonal = mag[:, i, i]
            c = _sum8(mag[:, :, i]) - diagonal
            r = _sum8(mag[:, i, :]) - diagonal
            live = (c != 0.0) & (r != 0.0)
            with np.errstate(divide='ignore', invalid='ignore'):
                f = 2.0 ** np.round(np.log2(np.sqrt(r / c)))
                change = live & (f != 1.0) & ((c * f + r / f) < 0.95 * (c + r))
            if not change.any():
                continue
            f = np.where(change, f, 1.0)
            b[:, :, i] *= f[:, None]
            b[:, i, :] /= f[:, None]
            mag[:, :, i] *= f[:, None]
            mag[:, i, :] /= f[:, None]
            d[:, i] *= f
            converged = False
        if converged:
            break
    return b, d


def expm_stack(a: np.ndarray) -> np.ndarray:
    """:func:`expm` of every matrix of a stack ``(K, 8, 8)``, the same bits as one by one."""
    bal, d = balance_stack(a)
    norm = np.max(np.sum(np.abs(bal), axis=-2), axis=-1)
    with np.errstate(divide='ignore'):
        squarings = np.where(norm > 0.5, np.ceil(np.log2(norm / 0.5)), 0).astype(int)
    squarings = np.maximum(squarings, 0)
    scaled = bal / (2.0 ** squarings.astype(float))[:, None, None]
    result = np.broadcast_to(np.eye(a.shape[-1]), a.shape).copy()
    term = result.copy()
    for n in range(1, 19):
        term = term @ scaled / n
        result = result + term
    for s in range(int(squarings.max(initial=0))):
        more = squarings > s
        result[more] = result[more] @ result[more]
    return result * d[:, :, None] / d[:, None, :]


def zoh_stack(a: np.ndarray, b: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`zoh` of every system of a stack: the same bits as one by one.

    ``a`` is ``(K, n, n)``, ``b`` ``(K, n, m)`` with ``n + m = 8``.
    """
    count, n, m = b.shape
    block = np.zeros((count, n + m, n + m))
    block[:, :n, :n] = a
    block[:, :n, n:] = b
    e = expm_stack(block * h)
    return e[:, :n, :n], e[:, :n, n:]
