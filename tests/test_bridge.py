"""Tests of the FE bridge model against closed-form Euler–Bernoulli results and the paper."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from numpy.testing import assert_allclose

from vbi.bridge import Bridge
from vbi.errors import ParameterError
from vbi.parameters import load_bridge, reference_values

E_CONCRETE = 3.5e10  # [N/m²], paper §2.1.2, all three spans

# Paper Table 2 (after González et al. 2011): span [m], J [m⁴], µ [kg/m], f1 [Hz], read from the
# shipped models (values) and their [reference] tables (published f1): one place for each.
TABLE_2 = [
    (bridge.span, bridge.second_moment, bridge.mass_per_length,
     reference_values(name, "bridge")["first_frequency"])
    for name, bridge in ((name, load_bridge(name)) for name in ("span15", "span25", "span35"))
]


def closed_form_frequency(mode: int, span: float, flexural_rigidity: float, mu: float) -> float:
    """Simply supported Euler–Bernoulli beam: f_n = (n² π / 2L²) √(EJ/µ) [Hz]."""
    return mode**2 * math.pi / (2.0 * span**2) * math.sqrt(flexural_rigidity / mu)


def bridge_25m(**overrides) -> Bridge:
    parameters = dict(
        span=25.0, youngs_modulus=E_CONCRETE, second_moment=1.3901, mass_per_length=18358.0,
        damping_ratio=0.03,
    )
    parameters.update(overrides)
    return Bridge(**parameters)


def simply_supported_point_load(x, a, span, load, flexural_rigidity):
    """Deflection w(x) and slope w'(x) of a simply supported beam under a downward point load.

    Closed form (e.g. Roark's Formulas for Stress and Strain, Table 8.1 case 1e), here with y up
    so the deflection is negative: for x <= a, w = −P b x (L² − b² − x²) / (6 L EJ), b = L − a;
    for x >= a the mirror image.
    """
    x = np.asarray(x, dtype=float)
    b = span - a
    left = x <= a
    xl, xr = x, span - x  # mirror coordinate for the right part
    w = np.where(
        left,
        -load * b * xl * (span**2 - b**2 - xl**2),
        -load * a * xr * (span**2 - a**2 - xr**2),
    ) / (6.0 * span * flexural_rigidity)
    slope = np.where(
        left,
        -load * b * (span**2 - b**2 - 3.0 * xl**2),
        load * a * (span**2 - a**2 - 3.0 * xr**2),
    ) / (6.0 * span * flexural_rigidity)
    return w, slope


# ------------------------------------------------------------------ frequencies
@pytest.mark.parametrize(("span", "second_moment", "mu", "f1_table"), TABLE_2)
def test_first_frequency_matches_paper_table_2(span, second_moment, mu, f1_table):
    bridge = Bridge(span, E_CONCRETE, second_moment, mu, 0.03)
    # Table 2 gives f1 to 3 significant figures (±0.5 in the last digit is ≤ 0.17 %); the
    # 20-element FE model is within 1e-6 of the closed form, so 0.5 % is a loose bound.
    assert_allclose(bridge.natural_frequencies(1)[0], f1_table, rtol=5e-3)


def test_fe_frequencies_match_closed_form():
    bridge = bridge_25m()
    modes = np.arange(1, 6)
    exact = [closed_form_frequency(m, 25.0, bridge.flexural_rigidity, 18358.0) for m in modes]
    # Hermite cubic elements, 20 per span: errors measured 4e-7 (mode 1) to 2.6e-4 (mode 5);
    # the FE frequencies are upper bounds (consistent mass, Rayleigh–Ritz).
    fe = bridge.natural_frequencies(5)
    assert_allclose(fe, exact, rtol=5e-4)
    assert np.all(fe > exact)


def test_first_frequency_converges_at_fourth_order():
    # Hermite cubic element: eigenvalue error O(h^(2(p+1-m))) = O(h^4) for p = 3, m = 2
    # (Strang & Fix 1973, §6.3). Coarse meshes keep the error far above round-off.
    exact = closed_form_frequency(1, 25.0, E_CONCRETE * 1.3901, 18358.0)
    errors = [
        bridge_25m(n_elements=n).natural_frequencies(1)[0] / exact - 1.0 for n in (2, 4, 8, 16)
    ]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # measured orders 3.93, 3.98, 3.99; asymptotic value 4
    assert_allclose(orders[-2:], 4.0, atol=0.1)


def test_from_first_frequency_reproduces_lab_beam():
    # SPEC §3: lab beam L = 5.4 m, µ = 52.26 kg/m, f1 = 2.7 Hz (measured) -> EJ ≈ 1.313e5 N m²
    lab = Bridge.from_first_frequency(5.4, 2.7, 52.26, 200e9, 0.016)
    assert_allclose(lab.flexural_rigidity, 1.313e5, rtol=1e-3)  # SPEC quotes 4 digits
    # closed-form EJ; the FE model then differs by its discretisation error (~4e-7)
    assert_allclose(lab.natural_frequencies(1)[0], 2.7, rtol=1e-6)


def test_natural_frequencies_rejects_too_many_modes():
    with pytest.raises(ParameterError, match="n_modes"):
        bridge_25m(n_elements=4).natural_frequencies(9)


# ------------------------------------------------------------------ damping
def test_rayleigh_damping_gives_xi_on_modes_1_and_2():
    bridge = bridge_25m()
    omega_squared, modes = scipy.linalg.eigh(bridge.stiffness_matrix, bridge.mass_matrix)
    omega = np.sqrt(omega_squared)
    # modal damping ξ_i = φ_iᵀ C φ_i / (2 ω_i) for mass-normalised φ_i (eigh normalises so)
    modal_damping = np.einsum("ji,jk,ki->i", modes, bridge.damping_matrix, modes) / (2.0 * omega)
    # exact by construction; the quadratic forms φᵀ(αM + βK)φ cancel digits
    # and eigh's eigenvectors carry round-off: measured 1.2e-10, allow 1e-8
    assert_allclose(modal_damping[:2], 0.03, rtol=1e-8)
    # Rayleigh damping is below ξ between ω1 and ω2 and grows beyond: check mode 3 is larger
    assert modal_damping[2] > 0.03
    alpha, beta = bridge.rayleigh_coefficients
    # ξ_i = α/(2ω_i) + βω_i/2 for every mode (Chopra, Dynamics of Structures, Eq. 11.4.3)
    assert_allclose(modal_damping, alpha / (2 * omega) + beta * omega / 2, rtol=1e-8)


def test_undamped_bridge_has_zero_damping_matrix():
    bridge = bridge_25m(damping_ratio=0.0)
    assert bridge.rayleigh_coefficients == (0.0, 0.0)
    assert not bridge.damping_matrix.any()


def test_matrices_are_symmetric_positive_definite_and_read_only():
    bridge = bridge_25m()
    for matrix in (bridge.mass_matrix, bridge.stiffness_matrix):
        assert matrix.shape == (bridge.n_free, bridge.n_free) == (40, 40)
        assert_allclose(matrix, matrix.T, rtol=0, atol=1e-12 * np.abs(matrix).max())
        assert np.linalg.eigvalsh(matrix).min() > 0
        with pytest.raises(ValueError, match="read-only"):
            matrix[0, 0] = 1.0


def test_mass_matrix_gives_kinetic_energy_of_a_sine_field():
    # uᵀ M u for the Hermite interpolant of w(x) = sin(πx/L) (nodal w and w') approximates
    # ∫ µ w² dx = µL/2; the interpolation error is O(h^4) (≈ 1e-7 here), so 1e-5 is ample.
    bridge = bridge_25m()
    x = bridge.node_positions
    k = np.pi / 25.0
    full = np.ravel(np.column_stack([np.sin(k * x), k * np.cos(k * x)]))
    free = full[np.r_[1 : full.size - 2, full.size - 1]]
    assert_allclose(free @ bridge.mass_matrix @ free, 18358.0 * 25.0 / 2.0, rtol=1e-5)


# ------------------------------------------------------------------ static load cases
def test_central_point_load_gives_pl3_over_48ej():
    bridge = bridge_25m()
    load = 1.0e5  # [N] downward
    w = np.linalg.solve(bridge.stiffness_matrix, -bridge.midspan_vector * load)
    expected = -load * 25.0**3 / (48.0 * bridge.flexural_rigidity)
    # exact for Hermite elements with a node at mid-span; tolerance is round-off in K
    assert_allclose(bridge.midspan_vector @ w, expected, rtol=1e-9)


def test_off_node_point_load_exact_at_nodes_and_corrected_at_the_load():
    bridge = bridge_25m()
    span, ej, load = 25.0, bridge.flexural_rigidity, 1.0e5
    a = 0.37 * span  # inside element 7 (h = 1.25 m), not at a node
    w = np.linalg.solve(bridge.stiffness_matrix, -bridge.location_vector(a) * load)
    exact_w, exact_slope = simply_supported_point_load(bridge.node_positions, a, span, load, ej)
    full_exact = np.ravel(np.column_stack([exact_w, exact_slope]))
    free = np.r_[1 : full_exact.size - 2, full_exact.size - 1]
    # Nodal deflections AND rotations are exact for Hermite beam elements with consistent
    # loads (Tong 1969): assert to round-off.
    assert_allclose(w, full_exact[free], rtol=1e-9, atol=1e-12 * np.abs(exact_w).max())
    # Inside the loaded element the FE field is one cubic, the exact field has a kink at a.
    # The difference is the deflection of that element clamped at both ends under P:
    # P a'³ b'³ / (3 EJ h³) (Roark, fixed-fixed beam, point load), a' = a − x_e, b' = h − a'.
    h = bridge.element_length
    a_local = a - 7 * h
    b_local = h - a_local
    fixed_fixed = load * a_local**3 * b_local**3 / (3.0 * ej * h**3)
    exact_at_load, _ = simply_supported_point_load(a, a, span, load, ej)
    fe_at_load = bridge.location_vector(a) @ w
    assert_allclose(fe_at_load - fixed_fixed, exact_at_load, rtol=1e-9)
    assert fixed_fixed / abs(exact_at_load) > 1e-5  # the correction is not negligible here


# ------------------------------------------------------------------ location vectors
def cubic_field(x, span=25.0):
    """A cubic that vanishes at both supports: w = x (L − x)(x + L/3), and its slope."""
    w = x * (span - x) * (x + span / 3.0)
    slope = (span - 2.0 * x) * (x + span / 3.0) + x * (span - x)
    return w, slope


def test_location_vector_reproduces_cubic_fields_exactly():
    bridge = bridge_25m(n_elements=7)  # odd count: mid-span inside an element
    nodes = bridge.node_positions
    w_nodes, slope_nodes = cubic_field(nodes)
    full = np.ravel(np.column_stack([w_nodes, slope_nodes]))
    dofs = full[np.r_[1 : full.size - 2, full.size - 1]]
    x = np.linspace(0.0, 25.0, 1001)
    w_exact, slope_exact = cubic_field(x)
    scale = np.abs(w_exact).max()
    # Hermite cubics span all cubics on each element: exact to round-off
    assert_allclose(bridge.location_vector(x) @ dofs, w_exact, rtol=0, atol=1e-12 * scale)
    assert_allclose(bridge.location_slope(x) @ dofs, slope_exact, rtol=0, atol=1e-11 * scale)


def test_location_vector_partition_of_unity_on_interior_elements():
    bridge = bridge_25m()
    labels = np.array(bridge.dof_labels)
    w_dofs = np.char.startswith(labels, "w_")
    # elements 1 .. n-2 have both end deflections free: the w shape functions sum to one
    # (rigid translation) and their slopes to zero
    x = np.linspace(bridge.element_length, 25.0 - bridge.element_length, 500)
    assert_allclose(bridge.location_vector(x)[:, w_dofs].sum(axis=1), 1.0, rtol=1e-13)
    assert_allclose(bridge.location_slope(x)[:, w_dofs].sum(axis=1), 0.0, atol=1e-13)


def test_location_vector_zero_off_the_beam():
    bridge = bridge_25m()
    off = np.array([-5.0, -1e-9, 25.0 + 1e-9, 40.0])
    assert not bridge.location_vector(off).any()
    assert not bridge.location_slope(off).any()
    # on the supports the deflection vanishes but the slope picks up the support rotation
    assert not bridge.location_vector(np.array([0.0, 25.0])).any()
    slope_ends = bridge.location_slope(np.array([0.0, 25.0]))
    assert_allclose(slope_ends[0, bridge.dof_labels.index("theta_0")], 1.0)
    assert_allclose(slope_ends[1, bridge.dof_labels.index("theta_20")], 1.0)


def test_location_vector_continuous_across_element_boundaries():
    bridge = bridge_25m()
    nodes = bridge.node_positions[1:-1]
    eps = 1e-9 * 25.0
    left, right = bridge.location_vector(nodes - eps), bridge.location_vector(nodes + eps)
    # C0 of N: jump O(eps · |N'|) ≤ 1e-8
    assert_allclose(left, right, rtol=0, atol=1e-7)
    left, right = bridge.location_slope(nodes - eps), bridge.location_slope(nodes + eps)
    # C1: the slopes are continuous too, jump O(eps · |N''|) ≈ eps · 6/h² ≈ 1e-7
    assert_allclose(left, right, rtol=0, atol=1e-6)


def test_location_slope_matches_finite_difference():
    bridge = bridge_25m()
    rng = np.random.default_rng(1)
    x = rng.uniform(0.01, 24.99, 200)
    step = 1e-5
    finite_difference = (bridge.location_vector(x + step) - bridge.location_vector(x - step)) / (
        2.0 * step
    )
    # central difference error step²/6 · |N'''| ≈ 1e-10 · 12/h³, plus round-off 1e-16/step
    assert_allclose(bridge.location_slope(x), finite_difference, rtol=0, atol=1e-8)


def test_location_vector_shapes_and_midspan():
    bridge = bridge_25m()
    assert bridge.location_vector(3.0).shape == (40,)
    assert bridge.location_vector(np.array([1.0, 2.0, 3.0])).shape == (3, 40)
    assert_allclose(bridge.location_vector(np.array([3.0]))[0], bridge.location_vector(3.0))
    midspan = bridge.midspan_vector
    assert_allclose(midspan[bridge.dof_labels.index("w_10")], 1.0)
    assert_allclose(np.delete(midspan, bridge.dof_labels.index("w_10")), 0.0, atol=1e-15)
    with pytest.raises(ParameterError, match="x must be"):
        bridge.location_vector(np.zeros((2, 2)))
    with pytest.raises(ParameterError, match="x must be finite"):
        bridge.location_vector(np.array([1.0, np.nan]))


def test_dof_labels_follow_documented_order():
    bridge = bridge_25m(n_elements=3)
    assert bridge.dof_labels == ("theta_0", "w_1", "theta_1", "w_2", "theta_2", "theta_3")
    assert bridge.n_free == 6


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("span", -1.0),
        ("youngs_modulus", 0.0),
        ("second_moment", float("nan")),
        ("mass_per_length", -5.0),
        ("damping_ratio", 1.0),
        ("damping_ratio", -0.01),
        ("n_elements", 1),
    ],
)
def test_invalid_parameters_name_the_field(field, value):
    with pytest.raises(ParameterError, match=field):
        bridge_25m(**{field: value})


def test_non_integer_elements_rejected():
    with pytest.raises(TypeError, match="n_elements"):
        bridge_25m(n_elements=20.0)
