"""Bridges on any supports, with sections and damage: frequencies against closed forms of
Euler–Bernoulli beams, damage against the Rayleigh quotient, bad input, parameter files."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from numpy.testing import assert_allclose

import vbi
from vbi.bridge import Bridge, Damage, Section, Support
from vbi.errors import ParameterError

E, J, MU = 3.5e10, 1.3901, 18358.0  # paper Table 2, 25 m section [N/m², m⁴, kg/m]


def frequency(beta_l: float, length: float) -> float:
    """f = (βL)² / (2π L²) √(EJ/µ) [Hz] for the section above."""
    return beta_l**2 / (2.0 * math.pi * length**2) * math.sqrt(E * J / MU)


def root(function, low: float, high: float) -> float:
    return scipy.optimize.brentq(function, low, high, xtol=1e-15, rtol=1e-15)


# Frequency equations of uniform Euler–Bernoulli beams in x = βL (e.g. Blevins, Formulas for
# Natural Frequency and Mode Shape, Table 8-1), solved here by brentq.
CLAMPED_PINNED = root(lambda x: math.sin(x) * math.cosh(x) - math.cos(x) * math.sinh(x), 3.5, 4.5)
CLAMPED_CLAMPED = root(lambda x: math.cos(x) * math.cosh(x) - 1.0, 4.0, 5.0)
CANTILEVER = root(lambda x: math.cos(x) * math.cosh(x) + 1.0, 1.0, 2.5)


def spring_supported_root(length: float, stiffness: float) -> float:
    """βa of the first symmetric mode of a pinned–pinned beam of length 2a on a mid spring k.

    Half beam w = A sin βx + B sinh βx (pinned at 0); at x = a symmetry gives w' = 0 and the
    spring's force is shared by the halves, 2 EJ w'''(a) = k w(a), so
    4 EJ β³ cos βa cosh βa + k (sin βa cosh βa − cos βa sinh βa) = 0
    (k = 0: βa = π/2, the simple span 2a; k → ∞: the clamped–pinned half).
    """
    a = length / 2.0

    def equation(y):
        beta = y / a
        return 4.0 * E * J * beta**3 * math.cos(y) * math.cosh(y) + stiffness * (
            math.sin(y) * math.cosh(y) - math.cos(y) * math.sinh(y))

    return root(equation, math.pi / 2.0, CLAMPED_PINNED)


SPRING = 48.0 * E * J / 20.0**3  # [N/m]: the beam's own mid-span stiffness for 2a = 20 m


CASES = {
    # name: (bridge for n elements per span, closed-form frequency, mode number)
    "two-span f1 = simple span": (
        lambda n: Bridge.continuous((20.0, 20.0), E, J, MU, 0.03, n_elements=2 * n),
        frequency(math.pi, 20.0), 1),
    "two-span f2 = clamped-pinned span": (
        lambda n: Bridge.continuous((20.0, 20.0), E, J, MU, 0.03, n_elements=2 * n),
        frequency(CLAMPED_PINNED, 20.0), 2),
    "clamped-clamped": (
        lambda n: Bridge(20.0, E, J, MU, 0.03, n_elements=n,
                         supports=(Support.fixed(0.0), Support.fixed(20.0))),
        frequency(CLAMPED_CLAMPED, 20.0), 1),
    "cantilever": (
        lambda n: Bridge(10.0, E, J, MU, 0.03, n_elements=n, supports=(Support.fixed(0.0),)),
        frequency(CANTILEVER, 10.0), 1),
    "pinned with an elastic mid support": (
        lambda n: Bridge(20.0, E, J, MU, 0.03, n_elements=n, supports=(
            Support.pinned(0.0), Support(10.0, SPRING), Support.pinned(20.0))),
        frequency(2.0 * spring_supported_root(20.0, SPRING), 20.0), 1),
}


@pytest.mark.parametrize("name", list(CASES))
def test_frequencies_match_closed_forms_at_fourth_order(name):
    make, exact, mode = CASES[name]
    errors = [make(n).natural_frequencies(mode)[-1] / exact - 1.0 for n in (2, 4, 8)]
    # stated mesh: 8 elements per span (per beam): the 0.1 %; measured 1e-7 to 4e-5
    assert abs(errors[-1]) <= 1e-3
    # Hermite cubics: eigenvalue error O(h⁴) (Strang & Fix 1973, §6.3), from above (Rayleigh–
    # Ritz with consistent mass); measured orders 3.9-4.1 between 4 and 8 elements
    assert errors[-1] > 0.0
    assert 3.7 < math.log2(errors[1] / errors[2]) < 4.3


def test_mid_spring_lowers_f1_between_its_limits():
    """The check of the reference itself: the spring root lies between the simple span
    (k = 0) and the clamped–pinned half span (k = ∞)."""
    assert math.pi / 2 < spring_supported_root(20.0, SPRING) < CLAMPED_PINNED
    assert spring_supported_root(20.0, 1e-6 * SPRING) == pytest.approx(math.pi / 2, rel=1e-6)


def test_simply_supported_default_is_the_papers_beam():
    default = Bridge(25.0, E, J, MU, 0.03)
    explicit = Bridge(25.0, E, J, MU, 0.03, supports=(Support(25.0), Support(0.0, math.inf, 0.0)))
    for name in ("mass_matrix", "stiffness_matrix", "damping_matrix"):
        assert np.array_equal(getattr(default, name), getattr(explicit, name))
    assert default.dof_labels == explicit.dof_labels
    assert_allclose(default.node_positions, np.linspace(0.0, 25.0, 21), rtol=0, atol=0)


def test_mesh_has_nodes_at_supports_sections_and_damage_limits():
    bridge = Bridge(70.0, E, J, MU, 0.03, n_elements=60,
                    supports=(Support(0.0), Support(20.0), Support(50.0), Support(70.0)),
                    sections=(Section(17.3, 20.0, (J, 2 * J)),),
                    damage=(Damage("zone", 0.1, start=31.1, end=33.9),))
    for x in (0.0, 17.3, 20.0, 31.1, 33.9, 50.0, 70.0):
        assert np.abs(bridge.node_positions - x).min() < 1e-9
    assert bridge.n_elements == 60
    assert bridge.element_lengths.sum() == pytest.approx(70.0, rel=1e-14)
    # segments share the elements so that the longest is as short as can be: 70 m / 60 = 1.17
    assert bridge.element_length < 1.5


def test_overhang_and_springs_enter_as_documented():
    bridge = Bridge(28.0, E, J, MU, 0.03, n_elements=28, supports=(
        Support(3.0, 2e8, 1e9), Support(23.0)))
    labels = bridge.dof_labels
    assert "w_0" in labels and "w_3" in labels and "w_23" not in labels  # spring at 3, rigid at 23
    # the spring stiffnesses sit on the diagonal of K besides the elements' contributions
    full = np.zeros((58, 58))
    for e, k_e in enumerate(bridge.element_stiffness_matrices):
        full[2 * e: 2 * e + 4, 2 * e: 2 * e + 4] += k_e
    k = bridge.stiffness_matrix
    i_w, i_theta = labels.index("w_3"), labels.index("theta_3")
    assert k[i_w, i_w] - full[6, 6] == pytest.approx(2e8, rel=1e-9)
    assert k[i_theta, i_theta] - full[7, 7] == pytest.approx(1e9, rel=1e-9)


# ------------------------------------------------------------------ damage
def first_mode(bridge: Bridge) -> tuple[float, np.ndarray]:
    values, modes = scipy.linalg.eigh(bridge.stiffness_matrix, bridge.mass_matrix,
                                      subset_by_index=[0, 0])
    return float(values[0]), modes[:, 0]


@pytest.mark.parametrize("element", [3, 10])
def test_stiffness_loss_in_one_element_lowers_f1_as_the_rayleigh_quotient_predicts(element):
    """Rayleigh quotient of the healthy first mode φ in the damaged beam,
    ω² ≈ φᵀ K_d φ / φᵀ M φ = ω0² − loss · φᵀ K_e φ: an upper bound, exact to first order in
    the loss, so the shortfall of its predicted drop is itself first order in the loss."""
    healthy = Bridge(25.0, E, J, MU, 0.03)
    lam0, phi = first_mode(healthy)
    shortfalls = []
    for loss in (0.1, 0.2):
        damaged = healthy.with_damage(Damage("element", loss, element=element))
        lam = first_mode(damaged)[0]
        quotient = phi @ damaged.stiffness_matrix @ phi  # φᵀ M φ = 1 (eigh normalises so)
        assert lam < quotient < lam0  # the quotient bounds ω² from above
        shortfalls.append(1.0 - (lam0 - quotient) / (lam0 - lam))
        # Tolerance: the healthy mode misses the curvature concentrating in the softened
        # element, for a statically determinate beam by the factor 1/(1 − loss) with the
        # moment held; the quotient's drop is short by about the loss itself (measured 9.0-9.8 %
        # at 10 %, 18-20 % at 20 %), and that estimate, ω² ≈ ω0² − loss/(1 − loss) · φᵀ K_e φ,
        # is within 3 % of the drop (measured 0.2-2.4 %).
        assert 0.8 * loss <= shortfalls[-1] <= 1.05 * loss
        element_energy = phi @ (healthy.stiffness_matrix - damaged.stiffness_matrix) @ phi / loss
        moment_held = lam0 - loss / (1.0 - loss) * element_energy
        assert abs((lam0 - moment_held) / (lam0 - lam) - 1.0) <= 0.03
    # first order: doubling the loss doubles the shortfall (measured 1.99-2.01)
    assert 1.8 < shortfalls[1] / shortfalls[0] < 2.2


def test_damage_kinds_change_the_right_elements_and_springs():
    healthy = Bridge(25.0, E, J, MU, 0.03)
    zone = healthy.with_damage(Damage("zone", 0.2, mass_loss=0.1, start=5.0, end=7.5))
    hit = np.flatnonzero(zone.element_flexural_rigidity[:, 0] != healthy.flexural_rigidity)
    assert list(hit) == [4, 5]  # 1.25 m elements 5.0-6.25 and 6.25-7.5
    assert_allclose(zone.element_flexural_rigidity[hit], 0.8 * E * J, rtol=1e-15)
    assert_allclose(zone.element_mass_per_length[hit], 0.9 * MU, rtol=1e-15)
    overall = healthy.with_damage(Damage("global", 0.19))
    # a uniform loss of EJ scales every frequency by √(1 − loss) (f ∝ √(EJ/µ))
    assert_allclose(overall.natural_frequencies(3), healthy.natural_frequencies(3)
                    * math.sqrt(0.81), rtol=1e-10)  # eigh round-off: measured 2.4e-12
    springs = Bridge(20.0, E, J, MU, 0.03, supports=(Support(0.0, 1e9, 1e10), Support(20.0)))
    lost = springs.with_damage(Damage("support", 0.4, support=0))
    assert_allclose(lost.support_stiffness[0], [0.6e9, 0.6e10])
    assert lost.natural_frequencies(1)[0] < springs.natural_frequencies(1)[0]


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    ("make", "error", "match"),
    [
        (lambda: Bridge(20.0, E, J, MU, 0.03, supports=(Support(-1.0), Support(20.0))),
         ParameterError, r"support x = -1 m is off the deck"),
        (lambda: Bridge(20.0, E, J, MU, 0.03, supports=(Support(0.0), Support(20.5))),
         ParameterError, r"support x = 20.5 m is off the deck"),
        (lambda: Bridge(20.0, E, J, MU, 0.03, supports=(Support(0.0), Support(0.0))),
         ParameterError, "two supports at x = 0 m"),
        (lambda: Bridge(20.0, E, J, MU, 0.03, supports=()), ParameterError, "must not be empty"),
        (lambda: Support(3.0, -1.0), ParameterError, "vertical_stiffness must be >= 0"),
        (lambda: Support(3.0, math.inf, -5.0), ParameterError, "rotational_stiffness must be >= 0"),
        (lambda: Support(3.0, float("nan")), ParameterError, "vertical_stiffness must be finite"),
        (lambda: Support(3.0, 0.0, 0.0), ParameterError, "restrains nothing"),
        (lambda: Bridge(20.0, E, 0.0, MU, 0.03), ParameterError, "second_moment must be > 0"),
        (lambda: Section(0.0, 5.0, (J, 0.0)), ParameterError, r"second_moment\[1\] must be > 0"),
        (lambda: Section(0.0, 5.0, J, -3.0), ParameterError, "mass_per_length must be > 0"),
        (lambda: Section(5.0, 5.0, J), ParameterError, "must be > its start"),
        (lambda: Bridge(20.0, E, J, MU, 0.03, sections=(Section(15.0, 22.0, J),)),
         ParameterError, "section end x = 22 m is off the deck"),
        (lambda: Bridge(20.0, E, J, MU, 0.03, sections=(Section(0.0, 6.0, J),
                                                        Section(5.0, 8.0, J))),
         ParameterError, "overlap"),
        (lambda: Damage("element", 1.0, element=2), ParameterError, r"stiffness_loss must be a "
         r"fraction in \[0, 1\)"),
        (lambda: Damage("global", 0.2, mass_loss=1.2), ParameterError, "mass_loss must be"),
        (lambda: Damage("element", -0.1, element=2), ParameterError, "stiffness_loss must be"),
        (lambda: Damage("crack", 0.2), ParameterError, "damage kind must be one of"),
        (lambda: Damage("zone", 0.2, start=3.0), ParameterError, "needs end"),
        (lambda: Damage("global", 0.2, element=3), ParameterError, "does not apply"),
        (lambda: Damage("support", 0.2, support=0, mass_loss=0.1), ParameterError, "mass_loss"),
        (lambda: Bridge(20.0, E, J, MU, 0.03, damage=(Damage("zone", 0.2, start=18.0,
                                                             end=21.0),)),
         ParameterError, "damage zone end x = 21 m is off the deck"),
        (lambda: Bridge(20.0, E, J, MU, 0.03, damage=(Damage("element", 0.2, element=20),)),
         ParameterError, r"damage element 20 does not exist: the mesh has elements 0 \.\. 19"),
        (lambda: Bridge(20.0, E, J, MU, 0.03, damage=(Damage("support", 0.2, support=0),)),
         ParameterError, "a rigid \\(inf\\) stiffness cannot lose a fraction"),
        (lambda: Bridge(20.0, E, J, MU, 0.03, damage=(Damage("support", 0.2, support=2),)),
         ParameterError, "damage support 2 does not exist"),
        (lambda: Bridge(20.0, E, J, MU, 0.03, n_elements=2, supports=(
            Support(0.0), Support(5.0), Support(20.0)), sections=(Section(7.0, 9.0, J),)),
         ParameterError, "n_elements = 2 is fewer than the 4 stretches"),
        (lambda: Bridge(20.0, E, J, MU, 0.03, supports=[0.0, 20.0]), TypeError,
         "supports must hold vbi.bridge.Support"),
    ],
)
def test_bad_bridges_raise_naming_the_problem(make, error, match):
    with pytest.raises(error, match=match):
        make()


@pytest.mark.parametrize(
    ("supports", "motion", "dof"),
    [
        ((Support.pinned(5.0),), "rotate as a rigid body about x = 5 m", "theta_5"),
        ((Support(5.0, 0.0, 1e9), Support(12.0, 0.0, math.inf)), "translate vertically",
         "w_0"),
        ((Support(0.0, 0.0, 1e9),), "translate vertically", "w_0"),
    ],
)
def test_mechanisms_are_found_from_the_stiffness_matrix(supports, motion, dof):
    with pytest.raises(ParameterError, match="leave a mechanism") as info:
        Bridge(20.0, E, J, MU, 0.03, supports=supports)
    assert motion in str(info.value) and f"DOF {dof} is free" in str(info.value)


def test_weak_but_sound_supports_are_not_a_mechanism():
    # a soft spring (1e-6 of the beam's own 48EJ/L³) still restrains: f1 is tiny but real
    weak = Bridge(20.0, E, J, MU, 0.0, supports=(Support(0.0), Support(20.0, 1e-6 * SPRING)))
    assert weak.natural_frequencies(1)[0] > 0.0
    # a cantilever on a fine mesh keeps its smallest scaled eigenvalue above the threshold
    Bridge(10.0, E, J, MU, 0.0, n_elements=200, supports=(Support.fixed(0.0),))


# ------------------------------------------------------------------ parameter files
def test_shipped_multi_span_bridges():
    two = vbi.load_bridge("span2x20")
    assert_allclose(two.support_positions, [0.0, 20.0, 40.0])
    # f1 of two equal continuous spans is the simple span's (see CASES); the file's reference
    f_ref = vbi.parameters.reference_values("span2x20", "bridge")["first_frequency"]
    assert two.natural_frequencies(1)[0] == pytest.approx(f_ref, rel=1e-3)
    three = vbi.load_bridge("span20-30-20")
    assert_allclose(three.support_positions, [0.0, 20.0, 50.0, 70.0])
    assert three.n_elements == 60
    assert {"span2x20", "span20-30-20"} <= set(vbi.available_bridges())


def write(tmp_path, text: str):
    path = tmp_path / "bridge.toml"
    path.write_text('kind = "bridge"\nname = "user"\n'
                    'span = { value = 30.0, unit = "m" }\n'
                    'youngs_modulus = { value = 3.5e10, unit = "N/m^2" }\n'
                    'second_moment = { value = 1.0, unit = "m^4" }\n'
                    'mass_per_length = { value = 1.5e4, unit = "kg/m" }\n'
                    'damping_ratio = { value = 0.02, unit = "1" }\n' + text)
    return path


def test_bridge_file_with_supports_sections_and_damage(tmp_path):
    path = write(tmp_path, """
[[support]]
position = { value = 0.0, unit = "m" }
rotational_stiffness = { value = 2e9, unit = "N m/rad" }
[[support]]
position = { value = 26.0, unit = "m" }
vertical_stiffness = { value = 5e8, unit = "N/m" }
[[section]]
start = { value = 20.0, unit = "m" }
end = { value = 26.0, unit = "m" }
second_moment = { value = [1.0, 1.8], unit = "m^4" }
mass_per_length = { value = 1.7e4, unit = "kg/m" }
[[damage]]
kind = "zone"
start = { value = 10.0, unit = "m" }
end = { value = 12.0, unit = "m" }
stiffness_loss = { value = 0.25, unit = "1" }
[[damage]]
kind = "support"
support = { value = 1, unit = "1" }
stiffness_loss = { value = 0.5, unit = "1" }
""")
    bridge = vbi.load_bridge(path)
    assert bridge.supports == (Support(0.0, math.inf, 2e9), Support(26.0, 5e8, 0.0))
    assert bridge.sections == (Section(20.0, 26.0, (1.0, 1.8), 1.7e4),)
    assert bridge.damage[0] == Damage("zone", 0.25, start=10.0, end=12.0)
    assert_allclose(bridge.support_stiffness[1], [2.5e8, 0.0])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('[[support]]\nposition = { value = 31.0, unit = "m" }\n', "support x = 31 m is off"),
        ('[[support]]\nposition = { value = 3.0, unit = "mm" }\n', "given in 'mm'"),
        ('[[support]]\nposition = { value = 3.0, unit = "m" }\nvertical_stiffness = '
         '{ value = -1.0, unit = "N/m" }\n', "vertical_stiffness = -1.0"),
        ('[[support]]\nposition = { value = inf, unit = "m" }\n', "position = inf must be finite"),
        ('[[support]]\nplace = { value = 3.0, unit = "m" }\n', "missing required key"),
        ('[[section]]\nstart = { value = 0.0, unit = "m" }\nend = { value = 5.0, unit = "m" }\n'
         'second_moment = { value = [1.0, 0.0], unit = "m^4" }\n', "second_moment = \\[1.0, 0.0\\]"),
        ('[[section]]\nstart = { value = 0.0, unit = "m" }\nend = { value = 5.0, unit = "m" }\n'
         'second_moment = { value = [1.0, 2.0, 3.0], unit = "m^4" }\n', "one number or a"),
        ('[[damage]]\nkind = "element"\nelement = { value = 3, unit = "1" }\n'
         'stiffness_loss = { value = 1.0, unit = "1" }\n', "stiffness_loss = 1.0 1; accepted"),
        ('[[damage]]\nkind = "dent"\nstiffness_loss = { value = 0.1, unit = "1" }\n',
         "kind must be one of"),
        ('[[damage]]\nkind = "zone"\nstart = { value = 0.0, unit = "m" }\n'
         'end = { value = 40.0, unit = "m" }\nstiffness_loss = { value = 0.1, unit = "1" }\n',
         "damage zone end x = 40 m is off the deck"),
        ('support = 3\n', "support must be an array of tables"),
    ],
)
def test_bad_bridge_files_name_the_key(tmp_path, text, match):
    with pytest.raises(ParameterError, match=match):
        vbi.load_bridge(write(tmp_path, text))
