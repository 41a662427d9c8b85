"""Matrix exponential and zero-order-hold discretisation, in numpy alone."""

import numpy as np


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring with a degree-18 Taylor series.

    After scaling ``||a|| <= 0.5`` the truncation error is below 0.5**19/19! ~ 1e-23,
    so the result is accurate to rounding; the tests compare it with scipy.linalg.expm.
    """
    a = np.asarray(a, dtype=float)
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
