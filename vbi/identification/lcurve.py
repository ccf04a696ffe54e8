"""Choice of the regularisation parameter by Hansen's L-curve (paper Eq. 12–13, Figure 4 part 6).

For a grid of λ the L-curve is the parametric curve ``(log E_norm(λ), log F_norm(λ))`` of the
residual norm (Eq. 12) against the norm of the force increments (Eq. 13). The chosen λ is the
point of maximum positive curvature (Hansen 1992), the corner between the arm where the data
are over-fitted (small λ: F_norm falls steeply as E_norm barely grows) and the arm where they are
over-smoothed (large λ).

Curvature needs second derivatives, which finite differences of a sampled curve make noisy. Both
coordinates are therefore smoothed and differentiated together by a Savitzky–Golay filter (local
cubic fit over ``_WINDOW`` consecutive grid points) against the grid index. The curvature of a
plane curve does not depend on its parametrisation, so the index is as good a parameter as
``log λ`` and a grid that is not log-uniform is handled the same way.

Candidates. The derivatives within half a window of either end of the grid come from one-sided
fits, and where the curve stands still (a plateau where neither norm changes with λ, as data that
see the forces directly give at small λ) the curvature is a ratio of rounding errors; only points
whose whole window lies inside the grid and on the moving part of the curve are candidates.

Fallback. There is no clear corner when no candidate has a positive curvature, or when the
maximum falls on the first or last of a run of candidates (the curvature still grows towards the
end: the grid does not bracket the corner). λ is then taken at the point of
the L-curve nearest the origin after each log coordinate has been scaled to [0, 1] (the "minimum
distance" corner, Belge, Kilmer & Miller 2002); the reason is stored in
:attr:`LCurve.fallback` and logged as a warning.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from vbi.identification import dp
from vbi.identification.registry import LamChoice, Problem

logger = logging.getLogger(__name__)

#: Points of the Savitzky–Golay window (odd) and the order of its local polynomial.
_WINDOW = 7
_POLYORDER = 3
#: Fewest grid points accepted for an L-curve.
MIN_GRID = 5
#: Relative speed along the curve below which it counts as standing still (curvature undefined).
_STATIONARY = 1e-2


@dataclass(frozen=True)
class LCurve:
    """The L-curve of one identification and its corner.

    Attributes
    ----------
    lam : ndarray, shape (n_lam,) [(m/s²)² / N²]
        Regularisation parameters (``B = λ I``), increasing.
    residual_norm : ndarray, shape (n_lam,) [m/s²]
        ``E_norm`` (Eq. 12).
    solution_norm : ndarray, shape (n_lam,) [N]
        ``F_norm`` (Eq. 13), the norm of the force increments ``r_j``.
    curvature : ndarray, shape (n_lam,) [-]
        Signed curvature of ``(ln E_norm, ln F_norm)`` after smoothing; positive at a corner.
    corner : int
        Index of the chosen λ.
    fallback : str or None
        Why the maximum curvature was not used (see the module docstring), or None.
    """

    lam: np.ndarray
    residual_norm: np.ndarray
    solution_norm: np.ndarray
    curvature: np.ndarray
    corner: int
    fallback: str | None

    @property
    def lam_corner(self) -> float:
        """The chosen λ [(m/s²)² / N²]."""
        return float(self.lam[self.corner])

    def plot(self, ax: Any = None) -> Any:
        """Draw the L-curve with its corner marked: :func:`vbi.plotting.plot_lcurve`."""
        from vbi.plotting import plot_lcurve

        return plot_lcurve(self.residual_norm, self.solution_norm, corner=self.corner, ax=ax)


def _derivatives(
    residual_norm: np.ndarray, solution_norm: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``x', y', x'', y''`` of ``(ln E, ln F)`` against the grid index (Savitzky–Golay)."""
    tiny = np.finfo(float).tiny
    x = np.log(np.maximum(residual_norm, tiny))
    y = np.log(np.maximum(solution_norm, tiny))
    window = min(_WINDOW, x.size - (1 - x.size % 2))  # largest odd window that fits
    order = min(_POLYORDER, window - 1)
    first, second = _savgol_derivatives(np.vstack((x, y)), window, order)
    return first[0], first[1], second[0], second[1]


def _savgol_derivatives(
    values: np.ndarray, window: int, order: int
) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives against the index by a Savitzky–Golay filter.

    Each point's derivatives are those of the least-squares polynomial of degree ``order``
    through the ``window`` (odd) points centred on it; the ``window // 2`` points at each end
    take the derivatives of the polynomial fitted to the first or last ``window`` points (what
    ``scipy.signal.savgol_filter(..., mode="interp")`` computes, here in numpy alone).

    Parameters
    ----------
    values : ndarray, shape (n_curves, n_points)
        Curves sampled at unit spacing of the index (n_points >= window > order).
    window, order : int

    Returns
    -------
    first, second : ndarray, shape (n_curves, n_points)
    """
    half = window // 2
    n_points = values.shape[1]
    offsets = np.arange(-half, half + 1, dtype=float)
    # polynomial coefficients of the fit are pinv(V) @ window values, V[k, p] = offset_k^p;
    # the derivatives at the centre are 1! c_1 and 2! c_2
    centre = np.linalg.pinv(np.vander(offsets, order + 1, increasing=True))
    windows = np.lib.stride_tricks.sliding_window_view(values, window, axis=1)
    first = np.empty_like(values)
    second = np.empty_like(values)
    first[:, half : n_points - half] = windows @ centre[1]
    second[:, half : n_points - half] = 2.0 * (windows @ centre[2])
    # ends: derivatives of the polynomial through the first / last window at its own points
    positions = np.arange(window, dtype=float)
    edge = np.linalg.pinv(np.vander(positions, order + 1, increasing=True))  # (order+1, window)
    powers = np.arange(order + 1)
    ends = ((values[:, :window], positions[:half], slice(0, half)),
            (values[:, -window:], positions[window - half :], slice(n_points - half, n_points)))
    for block, t, target in ends:
        coefficients = block @ edge.T  # (n_curves, order + 1), increasing powers
        first[:, target] = (powers[1:] * coefficients[:, 1:]) @ t ** (powers[1:, None] - 1)
        second[:, target] = (powers[2:] * (powers[2:] - 1) * coefficients[:, 2:]) @ (
            t ** (powers[2:, None] - 2)
        )
    return first, second


def _moving(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """Points where the curve moves: speed above ``_STATIONARY`` times the largest."""
    speed = np.hypot(dx, dy)
    return speed > _STATIONARY * speed.max()


def curvature(residual_norm: np.ndarray, solution_norm: np.ndarray) -> np.ndarray:
    """Signed curvature of ``(ln E, ln F)`` along the grid, smoothed before differentiating.

    ``κ = (x' y'' − x'' y') / (x'² + y'²)^{3/2}`` with ``x = ln E``, ``y = ln F`` and the
    derivatives taken from a Savitzky–Golay cubic fit against the grid index. Where the curve
    stands still (neither norm changes with λ, as on the plateau that data which see the forces
    directly give at small λ) the curvature is a ratio of rounding errors: points whose speed
    ``√(x'² + y'²)`` is below ``_STATIONARY`` times the largest are given κ = 0.

    Parameters
    ----------
    residual_norm, solution_norm : ndarray, shape (n_lam,)
        ``E_norm`` and ``F_norm`` for increasing λ (n_lam >= MIN_GRID).

    Returns
    -------
    ndarray, shape (n_lam,) [-]
    """
    dx, dy, ddx, ddy = _derivatives(residual_norm, solution_norm)
    moving = _moving(dx, dy)
    kappa = np.zeros_like(dx)
    kappa[moving] = (dx * ddy - ddx * dy)[moving] / np.hypot(dx, dy)[moving] ** 3
    return kappa


def corner(lam: np.ndarray, residual_norm: np.ndarray, solution_norm: np.ndarray) -> LCurve:
    """Corner of the L-curve by maximum curvature, with the documented fallback.

    Parameters
    ----------
    lam : ndarray, shape (n_lam,) [(m/s²)² / N²]
        Increasing grid (checked by the caller), n_lam >= MIN_GRID.
    residual_norm, solution_norm : ndarray, shape (n_lam,)
        ``E_norm`` (Eq. 12) and ``F_norm`` (Eq. 13) for each λ.

    Returns
    -------
    LCurve
    """
    kappa = curvature(residual_norm, solution_norm)
    n = lam.size
    # candidates: points whose whole smoothing window lies inside the grid and on the moving
    # part of the curve (fits that reach past an end or onto a plateau are not trusted)
    margin = min(_WINDOW, n) // 2
    moving = _moving(*_derivatives(residual_norm, solution_norm)[:2])
    usable = np.zeros(n, dtype=bool)
    for i in range(margin, n - margin):
        usable[i] = moving[i - margin : i + margin + 1].all()
    fallback = None
    if not usable.any():
        best = 0
        fallback = "the L-curve hardly moves over the grid (no usable point)"
    else:
        candidates = np.flatnonzero(usable)
        best = int(candidates[np.argmax(kappa[candidates])])
        if kappa[best] <= 0.0:
            fallback = "no usable point of the L-curve has a positive curvature"
        elif not (usable[best - 1] and usable[best + 1]):
            side = "small" if not usable[best - 1] else "large"
            fallback = (
                f"the curvature is largest at the {side}-λ end of the usable grid (λ = "
                f"{lam[best]:.3g}): the grid [{lam[0]:.3g}, {lam[-1]:.3g}] does not bracket "
                "the corner"
            )
    if fallback is not None:
        best = _nearest_origin(residual_norm, solution_norm)
        fallback += (
            f"; used the point nearest the origin of the scaled L-curve, λ = {lam[best]:.3g}"
        )
        logger.warning("L-curve: %s", fallback)
    return LCurve(
        lam=lam,
        residual_norm=residual_norm,
        solution_norm=solution_norm,
        curvature=kappa,
        corner=best,
        fallback=fallback,
    )


def _nearest_origin(residual_norm: np.ndarray, solution_norm: np.ndarray) -> int:
    """Index of the point nearest the origin once ``ln E`` and ``ln F`` are scaled to [0, 1]."""
    tiny = np.finfo(float).tiny
    scaled = []
    for values in (residual_norm, solution_norm):
        logs = np.log(np.maximum(values, tiny))
        span = logs.max() - logs.min()
        scaled.append((logs - logs.min()) / span if span > 0.0 else np.zeros_like(logs))
    return int(np.argmin(scaled[0] ** 2 + scaled[1] ** 2))


def choose(problem: Problem, lam_grid: np.ndarray) -> LamChoice:
    """λ rule ``"lcurve"`` of :data:`vbi.identification.registry.LAM_RULES`.

    The norms of Eq. (12)–(13) for every λ of the grid by one batched DP solution
    (:func:`vbi.identification.dp.solve`), then :func:`corner`; returns the corner's λ and the
    :class:`LCurve` (no scores).
    """
    solution = dp.solve(problem.system, problem.data, lam_grid, problem.initial_state,
                        initial_force_known=problem.initial_force_known, keep_states=False)
    curve = corner(lam_grid, solution.residual_norm, solution.increment_norm)
    return LamChoice(lam=curve.lam_corner, lcurve=curve)
