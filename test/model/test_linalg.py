# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""linalg.expm and linalg.zoh against scipy and against closed forms."""

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from axis_drive_ros.model.linalg import balance, expm, zoh


def _random_matrix(seed, n, norm):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    return a * (norm / np.linalg.norm(a, 1))


def _stiff_matrix(seed, n, fastest):
    """Stable, non-normal matrix with eigenvalues spread from -1e-3 to -fastest."""
    rng = np.random.default_rng(seed)
    q = np.linalg.qr(rng.standard_normal((n, n)))[0]
    lam = -np.logspace(-3, np.log10(fastest), n)
    return q @ (np.diag(lam) + 0.1 * fastest ** 0.5 * np.triu(rng.standard_normal((n, n)), 1)) @ q.T


@pytest.mark.parametrize('n', [1, 2, 5, 8])
@pytest.mark.parametrize('norm', [1e-3, 1e-1, 0.5, 1.0, 10.0, 100.0])
def test_expm_random_matches_scipy(n, norm):
    a = _random_matrix(1000 * n + int(norm * 1000), n, norm)
    ref = scipy.linalg.expm(a)
    np.testing.assert_allclose(expm(a), ref, rtol=1e-11, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize('n', [2, 3, 5, 7])
@pytest.mark.parametrize('fastest', [1e-3, 1.0, 1e2, 1e3, 1e4])
def test_expm_stiff_matches_scipy(n, fastest):
    a = _stiff_matrix(n + int(fastest), n, fastest)
    assert 1e-4 < np.linalg.norm(a, 1) < 1e5
    ref = scipy.linalg.expm(a)
    np.testing.assert_allclose(expm(a), ref, rtol=1e-9, atol=1e-11 * np.abs(ref).max())


@pytest.mark.parametrize('w, t', [(1.0, 0.3), (50.0, 0.01), (2e3, 1e-3), (1e4, 0.77)])
def test_expm_rotation_closed_form(w, t):
    a = np.array([[0.0, -w], [w, 0.0]]) * t
    c, s = np.cos(w * t), np.sin(w * t)
    np.testing.assert_allclose(expm(a), [[c, -s], [s, c]], rtol=0, atol=1e-11 * max(1, w * t))


@pytest.mark.parametrize('lam, mu, t', [(-1e4, -1.0, 1e-3), (-3.0, 2.0, 0.5),
                                        (-7e3, -7e3 + 1, 1e-3)])
def test_expm_upper_triangular_closed_form(lam, mu, t):
    # exp([[l, 1], [0, m]] t) = [[e^lt, (e^lt - e^mt)/(l - m)], [0, e^mt]]
    a = np.array([[lam, 1.0], [0.0, mu]]) * t
    el, em = np.exp(lam * t), np.exp(mu * t)
    ref = np.array([[el, (el - em) / (lam - mu)], [0.0, em]])
    np.testing.assert_allclose(expm(a), ref, rtol=1e-10, atol=1e-14)


def test_expm_nilpotent_and_zero():
    np.testing.assert_allclose(expm(np.zeros((3, 3))), np.eye(3), rtol=0, atol=0)
    a = np.array([[0.0, 2.0, 0.0], [0.0, 0.0, 3.0], [0.0, 0.0, 0.0]])
    # exp(N) = I + N + N^2 / 2 for N^3 = 0
    np.testing.assert_allclose(expm(a), [[1, 2, 3], [0, 1, 3], [0, 0, 1]], rtol=0, atol=1e-15)


@pytest.mark.parametrize('n, m', [(1, 1), (2, 1), (3, 2), (5, 3)])
@pytest.mark.parametrize('h', [1e-4, 1e-3, 0.1])
@pytest.mark.parametrize('scale', [1.0, 1e3])
def test_zoh_matches_cont2discrete(n, m, h, scale):
    rng = np.random.default_rng(7 * n + m)
    a = _stiff_matrix(n + m, n, scale) if n > 1 else np.array([[-scale]])
    b = rng.standard_normal((n, m))
    phi, gamma = zoh(a, b, h)
    ad, bd, *_ = scipy.signal.cont2discrete((a, b, np.eye(n), np.zeros((n, m))), h,
                                            method='zoh')
    np.testing.assert_allclose(phi, ad, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(gamma, bd, rtol=1e-9, atol=1e-13 * max(1.0, np.abs(bd).max()))


@pytest.mark.parametrize('lam, h', [(1.0, 1e-3), (333.3, 1e-3), (1e4, 1e-4), (1e-6, 1.0)])
def test_zoh_first_order_closed_form(lam, h):
    # x' = -lam x + u:  phi = exp(-lam h),  gamma = (1 - exp(-lam h)) / lam
    phi, gamma = zoh(np.array([[-lam]]), np.array([[1.0]]), h)
    np.testing.assert_allclose(phi[0, 0], np.exp(-lam * h), rtol=1e-13, atol=0)
    np.testing.assert_allclose(gamma[0, 0], -np.expm1(-lam * h) / lam, rtol=1e-10, atol=0)


def test_zoh_double_integrator_closed_form():
    # x1' = x2, x2' = u:  phi = [[1, h], [0, 1]],  gamma = [h^2 / 2, h]
    h = 2.5e-3
    phi, gamma = zoh(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]), h)
    np.testing.assert_allclose(phi, [[1.0, h], [0.0, 1.0]], rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(gamma[:, 0], [h * h / 2, h], rtol=1e-13, atol=0)


# Regression (found by these tests, fixed since): linalg.expm chooses the squarings from the
# 1-norm of the unbalanced matrix; for a badly scaled, strongly non-normal matrix (the
# drive: 1-norm 1.5e7 at h = 1 ms, 25 squarings) rounding is amplified ~2^s and the result
# is good to ~3e-9, not to rounding as documented


def _drive_block():
    """The default drive's [[A, B], [0, 0]] h (eqs. 2-4, h = 1 ms), numbers written out."""
    k, t1, t2, kt = 1.177e6, 9.549e-3, 942.5, 0.095
    g, kcs, r, la, ke, ktq, b = 150.0 * 0.25, 0.5, 0.5, 3e-3, 0.6, 0.6, 1e-3
    j = 3e-3 + 1.2114e-3
    a = np.zeros((8, 8))
    a[0, 1] = 1.0
    a[1, [1, 3, 5]] = [-t2, -kt, 1.0]
    a[2, :4] = [g * k / la, g * k * t1 / la, -(r + g * kcs) / la, -ke / la]
    a[3, [2, 3, 6]] = [ktq / j, -b / j, -1.0 / j]
    a[4, 3] = 1.0
    return a * 1e-3


@pytest.mark.parametrize('spread', [0, 4, 10])
def test_expm_diagonal_similarity_moderate(spread):
    # exp(S A S^-1) = S exp(A) S^-1; with power-of-two S the right side is exact
    a = _stiff_matrix(spread, 5, 10.0)
    s = 2.0 ** np.linspace(-spread / 2, spread / 2, 5).round()
    ref = scipy.linalg.expm(a) * s[:, None] / s[None, :]
    got = expm(a * s[:, None] / s[None, :])
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=0)


@pytest.mark.parametrize('spread', [20, 40])
def test_expm_diagonal_similarity_to_rounding(spread):
    a = _stiff_matrix(spread, 5, 10.0)
    s = 2.0 ** np.linspace(-spread / 2, spread / 2, 5).round()
    ref = scipy.linalg.expm(a) * s[:, None] / s[None, :]
    np.testing.assert_allclose(expm(a * s[:, None] / s[None, :]), ref, rtol=1e-10, atol=0)


def test_expm_badly_scaled_drive():
    m = _drive_block()
    assert np.linalg.norm(m, 1) > 1e7
    ref = scipy.linalg.expm(m)
    big = np.abs(ref) > 1e-12 * np.abs(ref).max()
    np.testing.assert_allclose(expm(m)[big], ref[big], rtol=1e-12, atol=0)


def _off_diagonal_norms(b):
    mag = np.abs(b)
    diag = np.diag(mag)
    return mag.sum(axis=0) - diag, mag.sum(axis=1) - diag     # columns, rows


@pytest.mark.parametrize('a', [
    [[0.0, 8.0], [2.0, 0.0]],               # row 0 four times its column: d = (2, 1)
    [[0.0, 2.0], [8.0, 0.0]],               # the other way: d = (1/2, 1)
    [[1, 1000], [1, 1]],                    # integers, as a caller may pass them
    [[1.0, 0.0, 0.0], [0.0, 0.0, 8.0], [0.0, 2.0, 0.0]],    # a decoupled row and column first
    _drive_block(),
    _stiff_matrix(3, 5, 10.0) * (2.0 ** np.arange(5))[None, :] / (2.0 ** np.arange(5))[:, None],
])
def test_balance_is_an_exact_power_of_two_similarity_with_equalised_norms(a):
    a = np.asarray(a)
    b, d = balance(a)
    assert b.dtype == float
    np.testing.assert_array_equal(np.log2(d), np.round(np.log2(d)))     # powers of two
    np.testing.assert_array_equal(b, a * d[None, :] / d[:, None])        # d^-1 a d, exactly
    # Converged (LAPACK's gebal rule): no power of two improves a row + column sum by 5 %,
    # so every off-diagonal row and column norm are within a factor 2.4 of each other.
    col, row = _off_diagonal_norms(b)
    both = (col > 0) & (row > 0)
    assert np.all(row[both] / col[both] < 2.4) and np.all(col[both] / row[both] < 2.4)


def test_balance_of_a_four_to_one_matrix():
    b, d = balance(np.array([[0.0, 8.0], [2.0, 0.0]]))
    np.testing.assert_array_equal(b, [[0.0, 4.0], [4.0, 0.0]])


@pytest.mark.parametrize('a', [[[1.0, 5.0], [0.0, 2.0]], [[1.0, 0.0], [5.0, 2.0]],
                               [[0.0, 3.0, 0.0], [0.0, 0.0, 4.0], [0.0, 0.0, 0.0]]])
def test_a_row_or_column_without_off_diagonal_entries_needs_no_division_by_zero(a):
    with np.errstate(all='raise'):
        got = expm(np.array(a))
    np.testing.assert_allclose(got, scipy.linalg.expm(np.array(a)), rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize('w', [1.4, 2.0, 3.0, 6.0])
def test_expm_rotation_to_rounding_above_the_scaling_threshold(w):
    # 1-norm w: scaled below 0.5 the degree-18 series is exact to rounding; scaled only to
    # 1.5 or 2 its truncation (2**19 / 19! ~ 4e-12) would show.
    c, s = np.cos(w), np.sin(w)
    np.testing.assert_allclose(expm(np.array([[0.0, -w], [w, 0.0]])), [[c, -s], [s, c]],
                               rtol=0, atol=4e-15)


def test_the_stacked_zoh_is_zoh_of_each_system_bit_for_bit():
    # The batch scheduler discretises its rows' drives at once (linalg.zoh_stack); each
    # must be the discretisation the row's single run computes (linalg.zoh), to the bit.
    from axis_drive_ros.model.linalg import zoh_stack
    from axis_drive_ros.model.machine import Machine
    rng = np.random.default_rng(3)
    systems = []
    for mass, gain, current in zip(*rng.uniform((100, 3e5, 2), (900, 4e6, 60), (12, 3)).T.tolist()):
        m = Machine.default().with_overrides([f'load.slide.mass={mass!r}',
                                              f'drive.preamplifier.gain={gain!r}',
                                              f'drive.amplifier.current_limit={current!r}'])
        drive, load = m.build('drive'), m.build('load')
        for mode in ((0, 0), (1, 0), (-1, 0), (0, 1), (1, -1)):
            systems.append(drive.linear_system(load.reflected_inertia, mode))
    systems += [(_stiff_matrix(s, 5, 1e4), rng.standard_normal((5, 3))) for s in range(20)]
    for h in (1e-3, 1e-4, 1e-4 / 2 ** 8):
        phi, gamma = zoh_stack(np.array([a for a, _ in systems]),
                               np.array([b for _, b in systems]), h)
        for (a, b), p, g in zip(systems, phi, gamma):
            one_phi, one_gamma = zoh(a, b, h)
            np.testing.assert_array_equal(p, one_phi)
            np.testing.assert_array_equal(g, one_gamma)
