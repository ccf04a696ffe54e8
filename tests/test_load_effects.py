"""Load effects (vbi.load_effects) against pycba, closed forms and an independent modal series.

pycba (Caprani, github.com/ccaprani/pycba) is a continuous-beam analysis package by other
authors, solving each span with exact prismatic (or flexibility-integrated) member matrices and
recovering moments and shears along the members from member end forces and span loads.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import scipy.integrate
import scipy.optimize
from numpy.testing import assert_allclose

import vbi
from vbi.bridge import Bridge, Damage, Support
from vbi.errors import ParameterError
from vbi.integrators import wilson_theta
from vbi.load_effects import compute_load_effects, internal_forces, static_dofs

pycba = pytest.importorskip("pycba")

#: 5-axle tractor–semitrailer (SPEC §11): axle spacings [m] and static loads [N], the latter
#: from the first row (P_axle*_N) of /work/shared/reference/vbi2d/c1_truck5_smooth/history.csv.
TRUCK5_SPACINGS = (3.0, 7.6, 1.1, 1.1)
TRUCK5_LOADS = (55162.2066, 105278.279, 78252.4774, 77319.8382, 76387.1989)


def spring_beam() -> Bridge:
    """Two 15 m spans on an elastic mid support (vertical spring), a rotational spring at the
    left end and a 3 m overhang at the right."""
    return Bridge(33.0, 3.5e10, 0.5273, 28125.0, 0.03, n_elements=33, supports=(
        Support(0.0, math.inf, 5e8), Support(15.0, 2e7), Support(30.0)))


BRIDGES = {
    "span2x20": lambda: vbi.load_bridge("span2x20"),
    "span20-30-20": lambda: vbi.load_bridge("span20-30-20"),
    "spring-beam": spring_beam,
}


def pycba_model(bridge: Bridge) -> tuple[list[float], list[float]]:
    """pycba spans and restraint vector of a vbi bridge: members between supports and ends."""
    nodes = np.unique(np.concatenate([[0.0, bridge.span], bridge.support_positions]))
    restraint = [0.0] * (2 * nodes.size)
    for support in bridge.supports:
        i = int(np.argmin(np.abs(nodes - support.position)))
        for k, value in enumerate((support.vertical_stiffness, support.rotational_stiffness)):
            restraint[2 * i + k] = -1 if value == math.inf else value
    return list(np.diff(nodes)), restraint


def pycba_static(bridge: Bridge, positions: np.ndarray, loads: np.ndarray):
    """pycba's moments and shears on its own output grid for point loads on the deck.

    Returns x (the grid without each member's padding points and without the points under a
    load, where the shear jumps), M and V there.
    """
    spans, restraint = pycba_model(bridge)
    ends = np.concatenate([[0.0], np.cumsum(spans)])
    load_matrix = []
    for x, load in zip(positions, loads, strict=True):
        if 0.0 <= x <= bridge.span:
            member = min(int(np.searchsorted(ends, x, side="right")) - 1, len(spans) - 1)
            load_matrix.append([member + 1, 2, float(load), float(x - ends[member])])
    analysis = pycba.BeamAnalysis(spans, bridge.flexural_rigidity, restraint, load_matrix)
    analysis.analyze()
    x, moment, shear = [], [], []
    for member in analysis.beam_results.vRes:
        x.append(member.x[1:-1])
        moment.append(member.M[1:-1])
        shear.append(member.V[1:-1])
    x, moment, shear = (np.concatenate(a) for a in (x, moment, shear))
    keep = np.all(np.abs(x[:, None] - positions[None, :]) > 1e-6, axis=1)
    keep &= np.abs(x - np.round(x / bridge.span) * bridge.span) > 1e-9  # deck ends
    supports = bridge.support_positions
    keep &= np.all(np.abs(x[:, None] - supports[None, :]) > 1e-9, axis=1)  # shear jumps
    return x[keep], moment[keep], shear[keep]


def vbi_static(bridge: Bridge, positions: np.ndarray, loads: np.ndarray, at: np.ndarray):
    """vbi's static moment and shear at ``at`` under loads at ``positions`` (one load case)."""
    where, load = positions[None, :], np.asarray(loads, dtype=float)[None, :]
    dofs = static_dofs(bridge, where, load)
    moment, shear = internal_forces(bridge, at, dofs, load_positions=where, loads=load)
    return moment[0], shear[0]


# ------------------------------------------------------------------ statics against pycba
@pytest.mark.parametrize("name", list(BRIDGES))
@pytest.mark.parametrize("effect", ["M", "V"])
def test_influence_lines_match_pycba(name, effect):
    """Moment and shear influence lines at points in every span (and on the overhang)."""
    bridge = BRIDGES[name]()
    spans, restraint = pycba_model(bridge)
    lines = pycba.InfluenceLines(spans, bridge.flexural_rigidity, restraint)
    lines.create_ils(step=bridge.span / 97.0)  # loads off pycba's 0.2 m output grid
    for fraction in (0.13, 0.31, 0.46, 0.77, 0.96):  # in every span, off the supports
        poi = fraction * bridge.span
        member, _ = lines.ba.beam.get_local_span_coords(poi)
        grid = lines.vResults[0].vRes[member].x
        poi = grid[np.abs(grid[1:-1] - poi).argmin() + 1]  # the grid point pycba reports
        load_x, eta = lines.get_il(poi, effect)
        where, unit = load_x[:, None], np.ones((load_x.size, 1))  # one load case per row
        effects = internal_forces(bridge, np.array([poi]), static_dofs(bridge, where, unit),
                                  load_positions=where, loads=unit)
        computed = effects[0 if effect == "M" else 1][:, 0]
        # Hermite elements with consistent loads give exact nodal displacements and, through
        # the element end forces and statics inside the element, exact moments and shears of a
        # prismatic beam; pycba is exact too: agreement to round-off, far inside the issue's
        # 0.1 % of the peak (shear ordinates of a load on the point itself are skipped).
        away = np.abs(load_x - poi) > 1e-6
        peak = np.abs(eta).max()
        assert np.abs(computed - eta)[away].max() <= 1e-3 * peak
        assert np.abs(computed - eta)[away].max() <= 1e-8 * peak


def axle_set(vehicle: str) -> tuple[np.ndarray, np.ndarray]:
    """Axle positions behind the front axle [m] and static loads [N], front to rear."""
    if vehicle == "halfcar":
        halfcar = vbi.load_vehicle("halfcar")
        offsets = halfcar.axle_offsets
        return offsets[0] - offsets, halfcar.static_axle_loads
    return np.concatenate([[0.0], np.cumsum(TRUCK5_SPACINGS)]), np.array(TRUCK5_LOADS)


@pytest.mark.parametrize("name", list(BRIDGES))
@pytest.mark.parametrize("vehicle", ["halfcar", "truck5"])
def test_static_moments_under_axle_sets_match_pycba(name, vehicle):
    """Static moments and shears along the whole deck for the vehicle at 13 positions; on the
    three-span bridge also with a mesh twice as fine (exact statics: the same answer)."""
    meshes = [BRIDGES[name]()]
    if name == "span20-30-20":
        b = meshes[0]
        meshes.append(Bridge(b.span, b.youngs_modulus, b.second_moment, b.mass_per_length,
                             0.03, n_elements=2 * b.n_elements, supports=b.supports))
    behind, loads = axle_set(vehicle)
    for bridge in meshes:
        worst_moment = worst_shear = 0.0
        for front in np.linspace(0.37, bridge.span + behind[-1] - 0.41, 13):
            positions = front - behind
            x, moment, shear = pycba_static(bridge, positions, loads)
            if x.size == 0 or np.abs(moment).max() == 0.0:
                continue
            m, v = vbi_static(bridge, positions, loads, x)
            worst_moment = max(worst_moment, np.abs(m - moment).max() / np.abs(moment).max())
            worst_shear = max(worst_shear, np.abs(v - shear).max() / np.abs(shear).max())
        # exact on both sides (see the influence lines): the issue asks for 0.1 % of the
        # peak; measured ~1e-12, so round-off is what is left
        assert worst_moment <= 1e-3 and worst_shear <= 1e-3
        assert worst_moment <= 1e-9 and worst_shear <= 1e-9


def haunched_girder_errors() -> tuple[list[float], float]:
    """A haunched two-span girder (J growing linearly to 2.5 J over 6 m each side of the pier),
    loaded by 100 kN in each span: relative errors of the pier moment of vbi (10, 20, 80
    elements) and of pycba's non-prismatic members (flexibility integration) against the force
    method (compatibility of the slopes over the pier, Σ ∫ (M0 + X m1) m1 / EI dx = 0,
    integrated by scipy's quad to 1e-13)."""
    span, j0, e, force = 20.0, 1.3901, 3.5e10, 1e5
    ej, haunch = e * j0, 2.5 * e * j0
    sections = (vbi.Section(14.0, 20.0, (j0, 2.5 * j0)), vbi.Section(20.0, 26.0, (2.5 * j0, j0)))
    loads_at = (8.3, 23.1)

    def rigidity(x):
        if 14.0 <= x <= 26.0:
            return ej + (haunch - ej) * (1.0 - abs(x - 20.0) / 6.0)
        return ej

    def free_moment(x):  # each span simply supported under its own load
        a, x_local = (loads_at[0], x) if x <= span else (loads_at[1] - span, x - span)
        return force * (span - a) * x_local / span if x_local <= a else force * a * (
            span - x_local) / span

    def unit_moment(x):  # unit hogging moment at the pier
        return x / span if x <= span else (2.0 * span - x) / span

    breaks = [8.3, 14.0, 20.0, 23.1, 26.0]
    d10 = scipy.integrate.quad(lambda x: free_moment(x) * unit_moment(x) / rigidity(x), 0.0,
                               2 * span, points=breaks, limit=400, epsabs=0, epsrel=1e-13)[0]
    d11 = scipy.integrate.quad(lambda x: unit_moment(x) ** 2 / rigidity(x), 0.0, 2 * span,
                               points=breaks, limit=400, epsabs=0, epsrel=1e-13)[0]
    exact = -d10 / d11  # sagging positive: the pier moment is hogging

    errors = []
    for n in (10, 20, 80):
        bridge = Bridge.continuous((span, span), e, j0, 18358.0, 0.03, n_elements=n,
                                   sections=sections)
        moment, _ = vbi_static(bridge, np.array(loads_at), [force, force], np.array([20.0]))
        errors.append(abs(moment[0] / exact - 1.0))

    from pycba.section import SectionEI

    members = [
        SectionEI().add_segment("const", [0.0, 14.0], ej).add_segment(
            "linear", [14.0, 20.0], [ej, haunch]),
        SectionEI().add_segment("linear", [0.0, 6.0], [haunch, ej]).add_segment(
            "const", [6.0, 20.0], ej),
    ]
    analysis = pycba.BeamAnalysis([span, span], members, [-1, 0, -1, 0, -1, 0],
                                  [[1, 2, force, loads_at[0]], [2, 2, force, loads_at[1] - span]])
    analysis.analyze()
    pier = analysis.beam_results.vRes[0].M[-2]  # last non-padding point of member 1: x = 20 m
    return errors, abs(pier / exact - 1.0)


def test_haunched_girder_converges_to_the_force_method_and_pycba():
    errors, pycba_error = haunched_girder_errors()
    # the Hermite cubic is not the exact deflection of a tapered element, so the error falls
    # with the mesh, not monotonically (it changes sign): measured 5.3e-5, 1.3e-6, 2.8e-8 for
    # 10, 20, 80 elements. The 0.1 % is met from 20 elements on; over the eightfold
    # refinement the error falls faster than third order.
    assert errors[1] <= 1e-3
    assert errors[2] < errors[0] / 8.0**3
    # pycba integrates the flexibility on its own grid: measured 3.2e-4 from the exact value
    assert pycba_error <= 1e-3


# ------------------------------------------------------------------ moving constant force
def moving_force_fe(bridge: Bridge, force: float, speed: float, dt: float, at: np.ndarray):
    """FE response to a downward force crossing the undamped beam: (time, w at ``at``, M at
    ``at``), integrated by Wilson-θ from rest."""
    time = np.arange(int(bridge.span / speed / dt) + 1) * dt
    where = (speed * time)[:, None]
    load = -force * bridge.location_vector(where[:, 0])
    zero = np.zeros(bridge.n_free)
    u, v, a = wilson_theta(bridge.mass_matrix, bridge.damping_matrix, bridge.stiffness_matrix,
                           load, dt, zero, zero, np.linalg.solve(bridge.mass_matrix, load[0]))
    moment, _ = internal_forces(bridge, at, u, v, a, load_positions=where,
                                loads=np.full(where.shape, force))
    return time, u @ bridge.location_vector(at).T, moment


def test_simply_supported_midspan_moment_matches_closed_form():
    """Frýba (1999) §1.2 for the moment: M(L/2, t) = EJ w'' = Σ EJ (nπ/L)² q_n sin(nπ/2), with
    q_n = 2P/(µL(ω_n² − Ω_n²)) (sin Ω_n t − (Ω_n/ω_n) sin ω_n t). Its quasi-static part sums
    to the closed form P·min(vt, L − vt)/2; the rest, summed to n = 1999, converges as n⁻³."""
    bridge = Bridge(25.0, 3.5e10, 1.3901, 18358.0, 0.0, n_elements=40)
    force, ej, mu, span = 1e5, bridge.flexural_rigidity, bridge.mass_per_length, bridge.span
    f1 = bridge.natural_frequencies(1)[0]
    speed = 0.2 * 2.0 * f1 * span  # speed parameter α = v / (2 f1 L) = 0.2 (about 41 m/s)
    time, _, moment = moving_force_fe(bridge, force, speed, 1.0 / (1000.0 * f1),
                                      np.array([12.5]))
    n = np.arange(1, 2000, 2)[:, None]
    omega = (n * np.pi / span) ** 2 * math.sqrt(ej / mu)
    forcing = n * np.pi * speed / span
    t = time[None, :]
    dynamic = (omega**2 / (omega**2 - forcing**2) * (np.sin(forcing * t) - forcing / omega
                                                       * np.sin(omega * t)) - np.sin(forcing * t))
    series = (2.0 * force * span / (n * np.pi) ** 2 * np.sin(n * np.pi / 2) * dynamic).sum(axis=0)
    expected = force * np.minimum(speed * time, span - speed * time) / 2.0 + series
    # budget: the series tail beyond n = 1999 is < 1e-6; 40 elements carry the modes of the
    # moment (80 or 160 change the figure by < 1e-5); what is left is Wilson-θ's error on the
    # higher modes that the moment (unlike the deflection) carries, largest as the force leaves
    # the span: measured 0.33 % of the peak at Δt = T1/1000 and 0.12 % at T1/4000. The issue
    # asks 0.5 %.
    assert np.abs(moment[:, 0] - expected).max() <= 5e-3 * np.abs(expected).max()


def continuous_modes(span: float, n_each: int):
    """Mode shapes of two equal pinned continuous spans, written independently of the FE model.

    Antisymmetric modes are those of one simply supported span, φ = sin(nπx/L) over 0..2L
    (β L = nπ); symmetric modes have each span pinned–clamped (zero slope over the pier):
    φ = sin βx − (sin βL / sinh βL) sinh βx on the first span, mirrored on the second, with
    tan βL = tanh βL.
    """
    modes = []
    for n in range(1, n_each + 1):
        beta = n * np.pi / span
        modes.append((beta, lambda x, b=beta: np.sin(b * x)))
        root = scipy.optimize.brentq(lambda y: np.sin(y) * np.cosh(y) - np.cos(y) * np.sinh(y),
                                     (n + 0.1) * np.pi, (n + 0.4) * np.pi)  # near (n + ¼)π
        beta = root / span

        def symmetric(x, b=beta):
            side = np.where(x <= span, x, 2.0 * span - x)
            return np.sin(b * side) - np.sin(b * span) / np.sinh(b * span) * np.sinh(b * side)

        modes.append((beta, symmetric))
    return modes


def two_span_moving_force() -> tuple[np.ndarray, np.ndarray]:
    """Frýba-type moving constant force on the continuous 2 x 20 m beam: the FE deflection at
    the middle of each span and the modal series Σ φ_n(x) q_n(t), with
    q̈_n + ω_n² q_n = −P φ_n(vt) / m_n from rest, m_n = ∫ µ φ_n² dx (the load interpolated
    linearly between samples and each step solved exactly: independent of vbi's integrators)."""
    bridge = Bridge.continuous((20.0, 20.0), 3.5e10, 1.3901, 18358.0, 0.0, n_elements=40)
    force, span, ej, mu = 1e5, 20.0, bridge.flexural_rigidity, bridge.mass_per_length
    speed = 30.0
    at = np.array([10.0, 30.0])
    time, deflection, _ = moving_force_fe(bridge, force, speed, 2e-4, at)
    modes = continuous_modes(span, 12)
    nodes, weights = np.polynomial.legendre.leggauss(400)
    xq = span * (nodes + 1.0)  # Gauss points on [0, 2L]
    wq = span * weights
    masses = np.array([mu * np.sum(wq * shape(xq) ** 2) for _, shape in modes])
    omegas = np.array([beta**2 * math.sqrt(ej / mu) for beta, _ in modes])

    # modal load p_n = −P φ_n(vt) / m_n, linear between samples; each step is then solved
    # exactly (Chopra, Dynamics of Structures, §5.2): with c = cos ωΔt, s = sin ωΔt,
    # q⁺ = q c + q̇ s/ω + p (1 − c)/ω² + Δp (Δt − s/ω)/(ω² Δt),
    # q̇⁺ = −q ω s + q̇ c + p s/ω + Δp (1 − c)/(ω² Δt)
    p = -force * np.array([shape(speed * time) for _, shape in modes]).T / masses
    dt = time[1] - time[0]
    c, s_ = np.cos(omegas * dt), np.sin(omegas * dt)
    k = omegas**2
    q = np.zeros((time.size, len(modes)))
    q_dot = np.zeros(len(modes))
    for i in range(time.size - 1):
        dp = p[i + 1] - p[i]
        q[i + 1] = q[i] * c + q_dot * s_ / omegas + p[i] * (1 - c) / k + dp * (
            dt - s_ / omegas) / (k * dt)
        q_dot = -q[i] * omegas * s_ + q_dot * c + p[i] * s_ / omegas + dp * (1 - c) / (k * dt)
    shapes = np.array([shape(at) for _, shape in modes])  # (n_modes, 2)
    return deflection, q @ shapes


def test_moving_force_on_two_spans_matches_modal_series():
    deflection, expected = two_span_moving_force()
    # 24 modes (to 1.1 kHz) leave a deflection tail below 1e-5 (it falls as n⁻⁴); the linear
    # load interpolation errs by O((vΔt)² φ'') ~ 1e-7; what is left is Wilson-θ's error at
    # 0.2 ms (T1/780; it is 0.1 % at 0.4 ms) and the FE modes of 20 elements per span (80
    # elements change the figure by < 2e-5): measured 0.04 % of the peak, the issue asks 0.5 %.
    for k in range(2):
        assert np.abs(deflection[:, k] - expected[:, k]).max() <= 5e-3 * np.abs(
            expected[:, k]).max()


# ------------------------------------------------------------------ from a Response
@pytest.fixture(scope="module")
def two_span_crossing():
    scenario = vbi.Scenario.from_names("halfcar", "span2x20", road_class="B", seed=3,
                                       approach_length=5.0, free_vibration=0.4)
    return scenario, vbi.simulate(scenario, solver="wilson")


def test_mesh_effects_consistent_at_nodes_and_with_positions(two_span_crossing):
    scenario, response = two_span_crossing
    mesh = compute_load_effects(response, "mesh")
    bridge = scenario.bridge
    assert_allclose(mesh.positions, bridge.node_positions)
    # the deflection at the nodes is the w DOF itself (zero at the rigid supports)
    w = bridge.expand(response.bridge_dofs)[:, 0::2]
    assert_allclose(mesh.displacement, w, rtol=0, atol=1e-15)
    # each element's end forces include inertia, damping and the wheel loads, so the two
    # elements at a free node differ by the residual of the nodal equation of motion at the
    # sample times, which Wilson-θ (equilibrium at t + θΔt) leaves at O(Δt²): compare the two
    # one-sided values just off a node, at 1 ms and 0.5 ms
    node = 7
    x = bridge.node_positions[node] + np.array([-1e-7, 1e-7])

    def jumps(effects):
        return [np.abs(getattr(effects, name)[:, 0] - getattr(effects, name)[:, 1]).max()
                / np.abs(getattr(mesh, name)).max() for name in ("moment", "shear")]

    sides = compute_load_effects(response, x)
    coarse = jumps(sides)
    fine = jumps(compute_load_effects(vbi.simulate(dataclasses.replace(scenario, substeps=2),
                                           solver="wilson"), x))
    # measured 9.9e-5 (moment) and 7.0e-4 (shear) of the peak at 1 ms, 2.3e-5 and 1.8e-4 at
    # 0.5 ms (Exudyn, which satisfies the equation at the samples: 2e-8)
    assert coarse[0] <= 2e-4 and coarse[1] <= 1.5e-3
    orders = np.log2(np.array(coarse) / np.array(fine))
    assert np.all((orders > 1.7) & (orders < 2.4)), orders
    # the mesh value at the node is the mean of the two sides
    peak = np.abs(mesh.moment).max()
    assert_allclose(mesh.moment[:, node], sides.moment.mean(axis=1), rtol=0, atol=1e-6 * peak)
    # a subset of positions gives the subset of the mesh
    some = compute_load_effects(response, bridge.node_positions[[3, 20, 31]])
    assert_allclose(some.moment, mesh.moment[:, [3, 20, 31]], rtol=1e-12, atol=1e-9 * peak)


def test_static_part_dynamic_amplification_and_envelope(two_span_crossing):
    scenario, response = two_span_crossing
    effects = compute_load_effects(response, np.array([0.0, 8.0, 20.0, 31.0]))
    # the static part: pycba under the static axle loads at the wheel positions at one time
    k = int(np.argmin(np.abs(response.axle_positions[:, 0] - (scenario.bridge_start + 12.3))))
    wheels = response.axle_positions[k] - scenario.bridge_start
    _, moment, _ = pycba_static(scenario.bridge, wheels, scenario.vehicle.static_axle_loads)
    x, _, _ = pycba_static(scenario.bridge, wheels, scenario.vehicle.static_axle_loads)
    grid = x[np.argmin(np.abs(x - 8.0))]
    static_here = compute_load_effects(response, np.array([grid])).static_moment[k, 0]
    assert_allclose(static_here, moment[np.argmin(np.abs(x - 8.0))],
                    rtol=1e-9)  # exact statics (see above)
    daf = effects.dynamic_amplification("moment")
    assert np.isnan(daf[0])  # no moment at a pinned end: the DAF is undefined
    total = np.abs(effects.moment[:, 1:]).max(axis=0)
    static = np.abs(effects.static_moment[:, 1:]).max(axis=0)
    assert_allclose(daf[1:], total / static, rtol=1e-12)
    assert np.all((daf[1:] > 0.9) & (daf[1:] < 1.5))  # a class B road at 22 m/s
    envelope = effects.envelope("moment")
    assert envelope.minimum[2] < 0.0 < envelope.maximum[1]  # hogging over the pier
    value, when, where = envelope.peak_minimum
    assert where == 20.0 and value == effects.moment[:, 2].min()
    assert effects.time[np.argmin(effects.moment[:, 2])] == when
    # the static deflection vanishes once the vehicle has left (free vibration goes on)
    gone = response.axle_positions.min(axis=1) > scenario.bridge_start + scenario.bridge.span
    assert gone.sum() > 300
    assert not effects.static_displacement[gone].any()
    assert np.abs(effects.displacement[gone, 1]).max() > 0.0


def test_free_vibration_decays_at_the_damping_ratio():
    """After the crossing the simply supported bridge rings in its first mode, whose Rayleigh
    damping ratio is ξ = 3 %: successive peaks of the mid-span deflection fall by
    exp(−2π ξ / √(1 − ξ²)) per period."""
    scenario = vbi.Scenario.from_names("halfcar", "span25", road_class="A", seed=0,
                                       approach_length=2.0, free_vibration=1.5, tyre_patch=None)
    response = vbi.simulate(scenario, solver="wilson")
    assert scenario.n_samples == int(round(scenario.duration * scenario.fs)) + 1
    gone = response.axle_positions[:, -1] > scenario.bridge_start + scenario.bridge.span + 1.0
    signal = response.midspan_displacement[gone]
    peaks = np.flatnonzero((signal[1:-1] > signal[:-2]) & (signal[1:-1] >= signal[2:])) + 1
    ratios = signal[peaks[1:]] / signal[peaks[:-1]]
    xi = 0.03
    # mode 3 (36.8 Hz, ξ3 = 7.4 %) has died out after the first peaks; the peak picking on a
    # 1 ms grid moves a 4.1 Hz peak by < 1e-4 of its value: 1 % of the decay per period
    assert_allclose(ratios[2:], math.exp(-2 * math.pi * xi / math.sqrt(1 - xi**2)), rtol=1e-2)


@pytest.mark.parametrize(
    ("positions", "match"),
    [
        (np.array([-0.5, 3.0]), "positions must lie on the deck"),
        (np.array([41.0]), "positions must lie on the deck"),
        ("nodes", "positions must be bridge coordinates"),
        (np.array([np.nan]), "positions must be finite"),
        (np.zeros((2, 2)), "non-empty 1-d"),
    ],
)
def test_positions_off_the_deck_are_refused(two_span_crossing, positions, match):
    _, response = two_span_crossing
    with pytest.raises(ParameterError, match=match):
        compute_load_effects(response, positions)


def test_load_effects_need_a_bridge_and_known_effects(two_span_crossing):
    _, response = two_span_crossing
    with pytest.raises(ParameterError, match="effect must be one of"):
        compute_load_effects(response, np.array([10.0])).dynamic_amplification("acceleration")
    road = vbi.Scenario.from_names("halfcar", None, distance=10.0)
    with pytest.raises(ParameterError, match="no bridge"):
        compute_load_effects(vbi.simulate(road, solver="wilson"), np.array([1.0]))


# ------------------------------------------------------------------ Exudyn against Wilson-θ
@pytest.mark.exudyn
@pytest.mark.parametrize("bridge", [
    "span2x20",
    Bridge(25.0, 3.5e10, 1.3901, 18358.0, 0.03, damage=(Damage("zone", 0.3, start=5.0,
                                                                 end=7.5),)),
], ids=["span2x20", "damaged-span25"])
def test_exudyn_agrees_with_wilson_on_new_bridges(bridge):
    pytest.importorskip("exudyn")
    scenario = vbi.Scenario.from_names("halfcar", bridge, road_class="A", seed=5,
                                       approach_length=3.0, substeps=2)
    wilson = vbi.simulate(scenario, solver="wilson")
    exudyn = vbi.simulate(scenario, solver="exudyn")
    at = np.array([6.0, 10.0, 20.0 if scenario.bridge.span == 40.0 else 12.5])
    a, b = compute_load_effects(wilson, at), compute_load_effects(exudyn, at)
    # both integrators are second order; at 0.5 ms their difference on span15-35 is below
    # 0.05 % of the peak (tests/test_exudyn.py: 0.19 % at 1 ms, order 2): the 0.2 %
    for name in ("displacement", "moment", "shear"):
        reference = getattr(a, name)
        assert np.abs(getattr(b, name) - reference).max() <= 2e-3 * np.abs(reference).max()
    assert np.abs(exudyn.tyre_force - wilson.tyre_force).max() <= 2e-3 * np.abs(
        wilson.tyre_force).max()
