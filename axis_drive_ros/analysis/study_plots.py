# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Plots of a parameter study: metrics against each varied parameter, a tuning map of two."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _numbers(values) -> np.ndarray:
    """A column as floats, an undefined metric (None) as NaN."""
    return np.array([math.nan if v is None else float(v) for v in values])


def _is_numeric(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _panels(count: int):
    cols = min(3, count)
    rows = math.ceil(count / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    return fig, axes.flat


def _save(fig, path: str, title: str) -> None:
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_against(table, key: str, metrics, path: str, title: str) -> None:
    """``path``: each of ``metrics`` against parameter ``key``, one panel a metric.

    Every set is a point; with other parameters varied too, the spread at one value of
    ``key`` is their effect.
    """
    x = table.columns[key]
    fig, axes = _panels(len(metrics))
    for ax, name in zip(axes, metrics):
        ax.plot(x, _numbers(table.columns[name]), 'o', ms=3, alpha=0.7)
        ax.set_xlabel(key)
        ax.set_ylabel(name, fontsize=8)
        ax.grid(True, alpha=0.3)
    _save(fig, path, title)


def _on_grid(x: np.ndarray, y: np.ndarray):
    """The sets' grid, if they are exactly one (each point once); else None.

    Returns the sorted distinct values of ``x`` and ``y`` and each set's place on them.
    """
    xs, ix = np.unique(x, return_inverse=True)
    ys, iy = np.unique(y, return_inverse=True)
    if len(xs) < 2 or len(ys) < 2 or len(x) != len(xs) * len(ys):
        return None
    if len(set(zip(ix.tolist(), iy.tolist()))) != len(x):
        return None
    return xs, ys, ix, iy


def scaled_triangulation(x: np.ndarray, y: np.ndarray):
    """The Delaunay triangulation of the points with both axes scaled to their span.

    Triangulated as given, a parameter in hundreds beside one in units gives slivers
    across the whole range of the smaller one.
    """
    from matplotlib.tri import Triangulation

    def unit(v):
        span = np.ptp(v)
        return (v - v.min()) / span if span > 0 else v
    triangles = Triangulation(unit(x), unit(y)).triangles
    return Triangulation(x, y, triangles)


def plot_tuning_map(table, keys: tuple[str, str], metrics, path: str, title: str) -> bool:
    """``path``: each of ``metrics`` as a contour map over two numeric parameters.

    A grid is drawn as filled contours of its values; a sample as contours of its
    Delaunay triangulation (:func:`scaled_triangulation`), the sets marked.  False
    (nothing written) when a parameter is not a number or fewer than three distinct
    sets lie off one line.
    """
    kx, ky = keys
    if not (_is_numeric(table.columns[kx]) and _is_numeric(table.columns[ky])):
        return False
    x, y = _numbers(table.columns[kx]), _numbers(table.columns[ky])
    placed = _on_grid(x, y)
    if placed is None and np.linalg.matrix_rank(np.column_stack((x - x.mean(), y - y.mean()))) < 2:
        return False
    fig, axes = _panels(len(metrics))
    for ax, name in zip(axes, metrics):
        z = _numbers(table.columns[name])
        finite = z[np.isfinite(z)]
        if len(finite) < 3 or finite.min() == finite.max():
            what = (f'{finite[0]:.6g} wherever defined' if len(finite) >= 3
                    else f'defined in {len(finite)} of {len(z)} sets')
            ax.text(0.5, 0.5, what, ha='center', va='center', transform=ax.transAxes)
        elif placed is not None:
            xs, ys, ix, iy = placed
            grid = np.full((len(ys), len(xs)), math.nan)
            grid[iy, ix] = z
            shown = ax.contourf(xs, ys, np.ma.masked_invalid(grid), levels=12, cmap='viridis')
            fig.colorbar(shown, ax=ax).ax.tick_params(labelsize=7)
        else:
            ok = np.isfinite(z)
            shown = ax.tricontourf(scaled_triangulation(x[ok], y[ok]), z[ok], levels=12,
                                   cmap='viridis')
            fig.colorbar(shown, ax=ax).ax.tick_params(labelsize=7)
        ax.plot(x, y, 'k.', ms=2, alpha=0.5)
        ax.set_xlabel(kx, fontsize=8)
        ax.set_ylabel(ky, fontsize=8)
        ax.set_title(name, fontsize=9)
    _save(fig, path, title)
    return True
