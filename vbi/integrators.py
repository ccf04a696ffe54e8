"""Wilson-θ time integration of ``M ü + C(t) u̇ + K(t) u = f(t)`` (SPEC §5, paper §2.1.3).

The coupled vehicle–bridge system (paper Eq. 8) has a constant mass matrix and stiffness and
damping matrices that change as the wheels move, but only through a few columns: one per axle.
This module writes them as low-rank updates of constant matrices,

    K(t) = K0 + G(t) Vk(t)ᵀ,      C(t) = C0 + G(t) Vc(t)ᵀ,      G, Vk, Vc of shape (n, r),

and integrates with the Wilson-θ method (Wilson, Farhoomand & Bathe 1973; the constants as in
Weaver & Johnston 1987). :func:`wilson_theta` inverts the effective stiffness once and applies
the Woodbury identity to the rank-r update, with every per-step r×r solve done in vectorised form
before the time loop; :func:`wilson_theta_dense` is the plain reference implementation that
assembles and solves the full system at every step.

Conventions
-----------
Time runs along axis 0: ``load`` and the returned ``u, v, a`` have shape ``(n_steps + 1, n)``
at the step times ``t_k = k Δt``. The time-varying matrices are needed at the collocation times
``t_k + θΔt`` (k = 0 .. n_steps − 1) where Wilson-θ enforces equilibrium; evaluating them at
``t_k + Δt`` instead would add a first-order error. The load is extrapolated linearly to the
collocation time, ``f_k + θ (f_{k+1} − f_k)``, as the method prescribes.

Wilson-θ is unconditionally stable for linear systems with constant matrices for
``θ >= (1 + √3)/2 ≈ 1.366``; vbi accepts ``θ >= 1.37``. The paper uses ``θ = 1.421``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from vbi import _checks
from vbi.errors import ParameterError, ParameterTypeError, SolverError

__all__ = ["LowRankCoupling", "MIN_THETA", "wilson_theta", "wilson_theta_dense"]

logger = logging.getLogger(__name__)

#: Smallest accepted θ: unconditional stability needs θ >= (1 + √3)/2 ≈ 1.366.
MIN_THETA = 1.37

#: Largest accepted condition number of the constant effective stiffness K̂0.
_MAX_CONDITION = 1e12


@dataclass(frozen=True)
class LowRankCoupling:
    """Time-varying part of ``K(t) = K0 + G Vkᵀ`` and ``C(t) = C0 + G Vcᵀ``.

    All three arrays are given at the collocation times ``t_k + θΔt``, k = 0 .. n_steps − 1.

    Parameters
    ----------
    basis : ndarray, shape (n_steps, n, r)
        ``G``, e.g. the columns that carry the contact forces of the r axles.
    stiffness : ndarray, shape (n_steps, n, r)
        ``Vk`` [N/m or the unit of K].
    damping : ndarray, shape (n_steps, n, r)
        ``Vc`` [N s/m or the unit of C].
    """

    basis: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray

    def __post_init__(self) -> None:
        for field in ("basis", "stiffness", "damping"):
            array = _checks.finite_array(f"coupling.{field}", getattr(self, field), ndim=3)
            object.__setattr__(self, field, array)
        if not self.basis.shape == self.stiffness.shape == self.damping.shape:
            raise ParameterError(
                "coupling.basis, coupling.stiffness and coupling.damping must have the same "
                f"shape (n_steps, n, r); got {self.basis.shape}, {self.stiffness.shape} and "
                f"{self.damping.shape}"
            )

    @property
    def n_steps(self) -> int:
        """Number of time steps covered (one collocation time per step)."""
        return self.basis.shape[0]

    @property
    def rank(self) -> int:
        """``r``, the number of columns of the update (one per axle in VBI)."""
        return self.basis.shape[2]


class _WilsonConstants(NamedTuple):
    """The integration constants a0 .. a8 of SPEC §5 (Weaver & Johnston 1987)."""

    a0: float
    a1: float
    a2: float
    a3: float
    a4: float
    a5: float
    a6: float
    a7: float
    a8: float


def _update_matrices(k: _WilsonConstants, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The Wilson-θ update s⁺ = (T ⊗ I) s + (U ⊗ I) u_θ for s = (u, u̇, ü) (SPEC §5).

    Returns ``T`` of shape (3, 3) and ``U`` of shape (3, 1), to be expanded with ``np.kron``.
    """
    accel = np.array([-k.a4, k.a5, k.a6])  # ü⁺ = a4 (u_θ − u) + a5 u̇ + a6 ü
    t_small = np.vstack(
        [
            np.array([1.0, dt, 2.0 * k.a8]) + k.a8 * accel,  # u⁺ = u + Δt u̇ + a8 (ü⁺ + 2ü)
            np.array([0.0, 1.0, k.a7]) + k.a7 * accel,  # u̇⁺ = u̇ + a7 (ü⁺ + ü)
            accel,
        ]
    )
    u_column = np.array([[k.a8 * k.a4], [k.a7 * k.a4], [k.a4]])  # the u_θ terms of the rows
    return t_small, u_column


def _wilson_constants(dt: float, theta: float) -> _WilsonConstants:
    tau = theta * dt  # τ = θ Δt
    a0 = 6.0 / tau**2  # a0 = 6/τ²
    a1 = 3.0 / tau  # a1 = 3/τ
    return _WilsonConstants(
        a0=a0,
        a1=a1,
        a2=2.0 * a1,  # a2 = 2 a1
        a3=tau / 2.0,  # a3 = τ/2
        a4=a0 / theta,  # a4 = a0/θ
        a5=-2.0 * a1 / theta,  # a5 = −a2/θ
        a6=1.0 - 3.0 / theta,  # a6 = 1 − 3/θ
        a7=dt / 2.0,  # a7 = Δt/2
        a8=dt**2 / 6.0,  # a8 = Δt²/6
    )


class _Problem(NamedTuple):
    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    load: np.ndarray
    dt: float
    u0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    theta: float
    coupling: LowRankCoupling | None


def _check_problem(
    mass, damping, stiffness, load, dt, u0, v0, a0, theta, coupling
) -> _Problem:
    """Validate and convert the arguments shared by both integrators."""
    mass = _checks.finite_array("mass", mass, ndim=2)
    n = mass.shape[0]
    if mass.shape != (n, n):
        raise ParameterError(f"mass must be square, got shape {mass.shape}")
    damping = _checks.finite_array("damping", damping, ndim=2)
    stiffness = _checks.finite_array("stiffness", stiffness, ndim=2)
    for name, matrix in (("damping", damping), ("stiffness", stiffness)):
        if matrix.shape != (n, n):
            raise ParameterError(
                f"{name} must have the shape of mass, {(n, n)}; got {matrix.shape}"
            )
    load = _checks.finite_array("load", load, ndim=2)
    if load.shape[1] != n or load.shape[0] < 2:
        raise ParameterError(
            f"load must have shape (n_steps + 1, {n}) with n_steps >= 1 (n = {n} from mass); "
            f"got {load.shape}"
        )
    initial = []
    for name, value in (("u0", u0), ("v0", v0), ("a0", a0)):
        vector = _checks.finite_array(name, value, ndim=1)
        if vector.shape != (n,):
            raise ParameterError(f"{name} must have shape ({n},) like mass; got {vector.shape}")
        initial.append(vector)
    dt = _checks.positive("dt", dt)
    theta = _checks.real("theta", theta)
    if theta < MIN_THETA:
        raise ParameterError(
            f"theta must be >= {MIN_THETA} for unconditional stability of Wilson-θ "
            f"(the paper uses 1.421); got {theta!r}"
        )
    if not np.allclose(mass, mass.T, rtol=1e-12, atol=0.0):
        raise ParameterError("mass must be symmetric")
    try:
        np.linalg.cholesky(mass)
    except np.linalg.LinAlgError as exc:
        raise ParameterError(
            "mass must be positive definite (every DOF needs mass for Wilson-θ to be "
            "well conditioned)"
        ) from exc
    if coupling is not None:
        if not isinstance(coupling, LowRankCoupling):
            raise ParameterTypeError(
                f"coupling must be a LowRankCoupling or None, got {type(coupling).__name__}"
            )
        n_steps = load.shape[0] - 1
        if coupling.basis.shape[:2] != (n_steps, n):
            raise ParameterError(
                f"coupling arrays must have shape (n_steps, n, r) = ({n_steps}, {n}, r) to match "
                f"load {load.shape} and mass {mass.shape}; got {coupling.basis.shape}"
            )
    return _Problem(mass, damping, stiffness, load, dt, *initial, theta, coupling)


def _norm_1(matrices: np.ndarray) -> np.ndarray:
    """1-norms (maximum absolute column sum) of a stack of matrices, shape (m, r, r) -> (m,)."""
    return np.abs(matrices).sum(axis=-2).max(axis=-1)


def _raise_if_not_finite(states: np.ndarray, dt: float) -> None:
    finite = np.isfinite(states).all(axis=1)
    if not finite.all():
        step = int(np.argmin(finite))
        raise SolverError(
            f"Wilson-θ state became non-finite at step {step} (t = {step * dt:.6g} s); "
            "the system is unstable or its matrices are ill-scaled"
        )


def wilson_theta(
    mass: np.ndarray,
    damping: np.ndarray,
    stiffness: np.ndarray,
    load: np.ndarray,
    dt: float,
    u0: np.ndarray,
    v0: np.ndarray,
    a0: np.ndarray,
    *,
    theta: float = 1.421,
    coupling: LowRankCoupling | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integrate ``M ü + C(t) u̇ + K(t) u = f(t)`` with Wilson-θ and a low-rank K(t), C(t).

    With ``K(t) = K0 + G Vkᵀ`` and ``C(t) = C0 + G Vcᵀ`` the effective stiffness of every step
    is a rank-r update of a constant matrix, ``K̂ = K̂0 + G Wᵀ`` with
    ``K̂0 = K0 + a0 M + a1 C0`` and ``W = Vk + a1 Vc``. ``K̂0`` is factored once and each step
    is solved by the Woodbury identity; all per-step r×r capacitance matrices are inverted
    before the loop, which then costs a few matrix-vector products per step.

    Parameters
    ----------
    mass : ndarray, shape (n, n)
        Constant, symmetric positive definite mass matrix ``M``.
    damping : ndarray, shape (n, n)
        Constant part ``C0`` of the damping matrix (need not be symmetric).
    stiffness : ndarray, shape (n, n)
        Constant part ``K0`` of the stiffness matrix (need not be symmetric).
    load : ndarray, shape (n_steps + 1, n)
        ``f`` at the step times ``t_k = k Δt``.
    dt : float [s]
        Time step ``Δt``.
    u0, v0, a0 : ndarray, shape (n,)
        Displacement, velocity and acceleration at ``t = 0``; ``a0`` should satisfy the
        equations of motion at ``t = 0`` (otherwise the first steps carry a transient).
    theta : float, default 1.421
        Wilson's θ (the paper's value), at least :data:`MIN_THETA`.
    coupling : LowRankCoupling or None
        ``G, Vk, Vc`` at the collocation times ``t_k + θΔt``; None for constant matrices.

    Returns
    -------
    u, v, a : ndarray, shape (n_steps + 1, n)
        Displacement, velocity and acceleration at the step times.

    Raises
    ------
    ParameterError
        Inconsistent shapes, non-finite input, ``dt <= 0``, ``theta < 1.37`` or a mass matrix
        that is not symmetric positive definite.
    SolverError
        Ill-conditioned effective stiffness, or a state that became non-finite.

    See Also
    --------
    wilson_theta_dense : the same method with a full solve per step (reference).
    """
    p = _check_problem(mass, damping, stiffness, load, dt, u0, v0, a0, theta, coupling)
    n = p.mass.shape[0]
    n_steps = p.load.shape[0] - 1
    k = _wilson_constants(p.dt, p.theta)

    k_hat_0 = p.stiffness + k.a0 * p.mass + k.a1 * p.damping  # K̂0 = K0 + a0 M + a1 C0
    condition = np.linalg.cond(k_hat_0)
    if not condition < _MAX_CONDITION:
        raise SolverError(
            f"the effective stiffness K0 + a0 M + a1 C0 is ill-conditioned (cond = {condition:.3g}"
            f" > {_MAX_CONDITION:.0e}); check the scaling of mass, damping and stiffness"
        )
    # K̂0 is dominated by a0 M (M positive definite, a0 = 6/τ² large), so its explicit inverse
    # is accurate; one inverse lets every right-hand side below be a single matrix product.
    k_hat_0_inv = np.linalg.inv(k_hat_0)

    # The step is linear in the state s = (u, u̇, ü) of shape (3n,). Without coupling,
    #   ȳ = K̂0⁻¹ R̂ = K̂0⁻¹ F̂_j + B s,  F̂_j = f_j + θ (f_{j+1} − f_j),
    #   B s = K̂0⁻¹ [M (a0 u + a2 u̇ + 2 ü) + C0 (a1 u + 2 u̇ + a3 ü)],
    # and the update (ü⁺, u̇⁺, u⁺) from u_θ = ȳ is s⁺ = T s + U u_θ (see _update_matrices).
    inv_m = k_hat_0_inv @ p.mass  # K̂0⁻¹ M
    inv_c = k_hat_0_inv @ p.damping  # K̂0⁻¹ C0
    b_matrix = np.hstack(  # B, shape (n, 3n)
        [k.a0 * inv_m + k.a1 * inv_c, k.a2 * inv_m + 2.0 * inv_c, 2.0 * inv_m + k.a3 * inv_c]
    )
    load_theta = p.load[:-1] + p.theta * (p.load[1:] - p.load[:-1])  # F̂_j, (n_steps, n)
    y_load = load_theta @ k_hat_0_inv.T  # K̂0⁻¹ F̂_j, (n_steps, n)
    t_small, u_column = _update_matrices(k, p.dt)
    transition = np.kron(t_small, np.eye(n)) + np.kron(u_column, b_matrix)  # Φ = T + U B

    if p.coupling is not None:
        # With K̂ = K̂0 + G Wᵀ (W = Vk + a1 Vc) and R̂ = K̂0 ȳ + G c (c = Vcᵀ (a1 u + 2u̇ + a3ü)),
        # the Woodbury identity gives u_θ = ȳ + E (c − Wᵀ ȳ) with E = K̂0⁻¹G S⁻¹ and the
        # capacitance S = I + Wᵀ K̂0⁻¹ G. Substituted into s⁺ = T s + U u_θ:
        #   s⁺ = Φ s + b_j + P_j (X_j s),  P_j = U E_j,  X_j = Qc_j − W_jᵀ B,
        #   b_j = U (I − E_j W_jᵀ) K̂0⁻¹ F̂_j,  with Qc_j s = c.
        # (Arrays of shape (n_steps, ·, 3n) are written in place: fresh allocations dominate.)
        r = p.coupling.rank
        vc_t = p.coupling.damping.transpose(0, 2, 1)  # Vcᵀ, (n_steps, r, n)
        w_t = p.coupling.stiffness.transpose(0, 2, 1) + k.a1 * vc_t  # Wᵀ = (Vk + a1 Vc)ᵀ
        z = k_hat_0_inv @ p.coupling.basis  # Z = K̂0⁻¹ G, (n_steps, n, r)
        capacitance = np.eye(r) + w_t @ z  # S = I + Wᵀ K̂0⁻¹ G, (n_steps, r, r)
        try:
            capacitance_inv = np.linalg.inv(capacitance)
        except np.linalg.LinAlgError as exc:
            raise SolverError("the effective stiffness is singular at some step") from exc
        condition = _norm_1(capacitance) * _norm_1(capacitance_inv)  # 1-norm condition numbers
        worst = int(np.argmax(condition))
        if not condition[worst] < _MAX_CONDITION:
            raise SolverError(
                f"the effective stiffness is (nearly) singular at step {worst}: the Woodbury "
                f"capacitance matrix has condition number {condition[worst]:.3g}"
            )
        z_s_inv = z @ capacitance_inv  # E = K̂0⁻¹ G S⁻¹, (n_steps, n, r)
        gain = np.empty((n_steps, 3, n, r))
        np.multiply(u_column[None, :, :, None], z_s_inv[:, None], out=gain)
        gain = gain.reshape(n_steps, 3 * n, r)  # P = U E
        projection = np.empty((n_steps, r, 3 * n))
        np.matmul(w_t.reshape(-1, n), -b_matrix, out=projection.reshape(-1, 3 * n))  # −Wᵀ B
        for block, factor in enumerate((k.a1, 2.0, k.a3)):  # X = Qc − Wᵀ B, (n_steps, r, 3n)
            projection[:, :, block * n : (block + 1) * n] += factor * vc_t
        y_load -= (z_s_inv @ (w_t @ y_load[:, :, None]))[:, :, 0]  # (I − E Wᵀ) K̂0⁻¹ F̂
    forcing = np.kron(u_column.T, y_load)  # b_j = U (...) K̂0⁻¹ F̂_j, (n_steps, 3n)

    states = np.empty((n_steps + 1, 3 * n))  # rows s_k = (u_k, u̇_k, ü_k)
    states[0] = np.concatenate([p.u0, p.v0, p.a0])
    with np.errstate(over="ignore", invalid="ignore"):
        if p.coupling is None:
            for j in range(n_steps):
                states[j + 1] = transition @ states[j] + forcing[j]  # s⁺ = Φ s + b_j
        else:
            for j in range(n_steps):
                s = states[j]
                states[j + 1] = transition @ s + forcing[j] + gain[j] @ (projection[j] @ s)
    _raise_if_not_finite(states, p.dt)
    return states[:, :n].copy(), states[:, n : 2 * n].copy(), states[:, 2 * n :].copy()


def wilson_theta_dense(
    mass: np.ndarray,
    damping: np.ndarray,
    stiffness: np.ndarray,
    load: np.ndarray,
    dt: float,
    u0: np.ndarray,
    v0: np.ndarray,
    a0: np.ndarray,
    *,
    theta: float = 1.421,
    coupling: LowRankCoupling | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference Wilson-θ: assemble ``K(t)``, ``C(t)`` and solve the full system every step.

    Same arguments, returns and errors as :func:`wilson_theta`, which it checks in the tests.
    It costs a dense ``n × n`` solve per step, so use it for small systems or for a generic
    integrator whose matrices are not a low-rank update.

    Each step, with ``K``, ``C`` evaluated at ``t + θΔt`` (SPEC §5):
    ``K̂ = K + a0 M + a1 C``;
    ``R̂ = f_t + θ (f_{t+Δt} − f_t) + M (a0 u + a2 u̇ + 2 ü) + C (a1 u + 2 u̇ + a3 ü)``;
    ``K̂ u_θ = R̂``; ``ü⁺ = a4 (u_θ − u) + a5 u̇ + a6 ü``; ``u̇⁺ = u̇ + a7 (ü⁺ + ü)``;
    ``u⁺ = u + Δt u̇ + a8 (ü⁺ + 2 ü)``.
    """
    p = _check_problem(mass, damping, stiffness, load, dt, u0, v0, a0, theta, coupling)
    n_steps = p.load.shape[0] - 1
    k = _wilson_constants(p.dt, p.theta)
    u = np.empty_like(p.load)
    v = np.empty_like(p.load)
    a = np.empty_like(p.load)
    u[0], v[0], a[0] = p.u0, p.v0, p.a0
    with np.errstate(over="ignore", invalid="ignore"):
        for j in range(n_steps):
            k_t, c_t = p.stiffness, p.damping
            if p.coupling is not None:
                g = p.coupling.basis[j]
                k_t = k_t + g @ p.coupling.stiffness[j].T  # K(t+θΔt) = K0 + G Vkᵀ
                c_t = c_t + g @ p.coupling.damping[j].T  # C(t+θΔt) = C0 + G Vcᵀ
            k_hat = k_t + k.a0 * p.mass + k.a1 * c_t  # K̂ = K + a0 M + a1 C
            r_hat = (
                p.load[j] + p.theta * (p.load[j + 1] - p.load[j])  # R_t + θ (R_{t+Δt} − R_t)
                + p.mass @ (k.a0 * u[j] + k.a2 * v[j] + 2.0 * a[j])  # + M (a0 u + a2 u̇ + 2ü)
                + c_t @ (k.a1 * u[j] + 2.0 * v[j] + k.a3 * a[j])  # + C (a1 u + 2u̇ + a3 ü)
            )
            u_theta = np.linalg.solve(k_hat, r_hat)  # K̂ u_θ = R̂
            a[j + 1] = k.a4 * (u_theta - u[j]) + k.a5 * v[j] + k.a6 * a[j]  # ü⁺
            v[j + 1] = v[j] + k.a7 * (a[j + 1] + a[j])  # u̇⁺ = u̇ + a7 (ü⁺ + ü)
            u[j + 1] = u[j] + p.dt * v[j] + k.a8 * (a[j + 1] + 2.0 * a[j])  # u⁺
    _raise_if_not_finite(np.hstack([u, v, a]), p.dt)
    return u, v, a
