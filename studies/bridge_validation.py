"""Validation figures of the bridges and load effects (issue 13): prints what the tests assert.

Run ``python studies/bridge_validation.py`` from a checkout with the test extra (pycba)
installed. The references are those written in ``tests/test_bridge_supports.py`` and
``tests/test_load_effects.py`` (imported from there, so that each is written once):

1. FE frequencies against closed forms of Euler–Bernoulli beams, with the observed order.
2. Static moments and shears against pycba: influence lines and the half-car and 5-axle
   axle sets on span2x20, span20-30-20 and a beam with spring supports and an overhang.
3. Haunched girder against the force method (and pycba's flexibility integration).
4. Moving constant force: simply supported mid-span moment against Frýba's series; the two-span
   beam against a modal series of the continuous beam's own modes.
5. Element damage against the Rayleigh quotient of the healthy mode.
6. Exudyn against Wilson-θ on span2x20 and a damaged span25.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import test_bridge_supports as supports  # noqa: E402
import test_load_effects as effects  # noqa: E402

import vbi  # noqa: E402
from vbi.bridge import Bridge, Damage  # noqa: E402


def frequencies() -> None:
    print("1. frequencies: relative error at 2, 4, 8 elements per span, order between 4 and 8")
    for name, (make, exact, mode) in supports.CASES.items():
        errors = [make(n).natural_frequencies(mode)[-1] / exact - 1.0 for n in (2, 4, 8)]
        print(f"   {name:<38} f = {exact:8.4f} Hz  errors {errors[0]:.1e} {errors[1]:.1e} "
              f"{errors[2]:.1e}  order {math.log2(errors[1] / errors[2]):.2f}")


def statics() -> None:
    print("2. statics against pycba: max |vbi - pycba| / peak over the deck")
    for name, make in effects.BRIDGES.items():
        bridge = make()
        for vehicle in ("halfcar", "truck5"):
            behind, loads = effects.axle_set(vehicle)
            worst = [0.0, 0.0]
            for front in np.linspace(0.37, bridge.span + behind[-1] - 0.41, 13):
                x, moment, shear = effects.pycba_static(bridge, front - behind, loads)
                if x.size == 0 or np.abs(moment).max() == 0.0:
                    continue
                m, v = effects.vbi_static(bridge, front - behind, loads, x)
                worst[0] = max(worst[0], np.abs(m - moment).max() / np.abs(moment).max())
                worst[1] = max(worst[1], np.abs(v - shear).max() / np.abs(shear).max())
            print(f"   {name:<13} {vehicle:<8} moment {worst[0]:.1e}  shear {worst[1]:.1e}")


def moving_force() -> None:
    print("4. moving constant force")
    bridge = Bridge(25.0, 3.5e10, 1.3901, 18358.0, 0.0, n_elements=40)
    f1 = bridge.natural_frequencies(1)[0]
    speed = 0.4 * f1 * bridge.span
    time, _, moment = effects.moving_force_fe(bridge, 1e5, speed, 1.0 / (1000.0 * f1),
                                              np.array([12.5]))
    n = np.arange(1, 2000, 2)[:, None]
    omega = (n * np.pi / 25.0) ** 2 * math.sqrt(bridge.flexural_rigidity / 18358.0)
    forcing = n * np.pi * speed / 25.0
    t = time[None, :]
    dynamic = omega**2 / (omega**2 - forcing**2) * (
        np.sin(forcing * t) - forcing / omega * np.sin(omega * t)) - np.sin(forcing * t)
    expected = 1e5 * np.minimum(speed * time, 25.0 - speed * time) / 2.0 + (
        2e5 * 25.0 / (n * np.pi) ** 2 * np.sin(n * np.pi / 2) * dynamic).sum(axis=0)
    print(f"   simply supported mid-span moment, alpha = 0.2: max error "
          f"{np.abs(moment[:, 0] - expected).max() / np.abs(expected).max():.2e} of the peak")
    deflection, series = effects.two_span_moving_force()
    errors = np.abs(deflection - series).max(axis=0) / np.abs(series).max(axis=0)
    print(f"   two spans, 30 m/s, deflection at x = 10 and 30 m against the modal series: "
          f"{errors[0]:.2e}, {errors[1]:.2e} of the peak")


def haunch() -> None:
    errors, pycba_error = effects.haunched_girder_errors()
    print("3. haunched girder, pier moment against the force method: vbi (10, 20, 80 elements) "
          + ", ".join(f"{e:.1e}" for e in errors) + f"; pycba {pycba_error:.1e}")


def damage() -> None:
    print("5. 20 % loss in one element of span25: drop of f1, Rayleigh quotient / actual")
    healthy = Bridge(25.0, 3.5e10, 1.3901, 18358.0, 0.03)
    lam0, phi = supports.first_mode(healthy)
    for element in (3, 10):
        damaged = healthy.with_damage(Damage("element", 0.2, element=element))
        lam = supports.first_mode(damaged)[0]
        quotient = phi @ damaged.stiffness_matrix @ phi
        energy = phi @ (healthy.stiffness_matrix - damaged.stiffness_matrix) @ phi / 0.2
        held = lam0 - 0.2 / 0.8 * energy
        f0, f = math.sqrt(lam0) / (2 * math.pi), math.sqrt(lam) / (2 * math.pi)
        print(f"   element {element:2d}: f1 {f0:.4f} -> {f:.4f} Hz; quotient drop / actual "
              f"{(lam0 - quotient) / (lam0 - lam):.3f}, moment-held estimate "
              f"{(lam0 - held) / (lam0 - lam):.3f}")


def engines() -> None:
    print("6. Exudyn against Wilson-theta (0.5 ms): max difference / peak")
    for label, bridge in (("span2x20", "span2x20"), ("damaged span25", Bridge(
            25.0, 3.5e10, 1.3901, 18358.0, 0.03,
            damage=(Damage("zone", 0.3, start=5.0, end=7.5),)))):
        scenario = vbi.Scenario.from_names("halfcar", bridge, road_class="A", seed=5,
                                           approach_length=3.0, substeps=2)
        a = vbi.simulate(scenario, solver="wilson")
        b = vbi.simulate(scenario, solver="exudyn")
        at = np.array([6.0, 10.0, 20.0 if scenario.bridge.span == 40.0 else 12.5])
        ea, eb = vbi.compute_load_effects(a, at), vbi.compute_load_effects(b, at)
        figures = {name: np.abs(getattr(eb, name) - getattr(ea, name)).max()
                   / np.abs(getattr(ea, name)).max() for name in ("displacement", "moment",
                                                                   "shear")}
        figures["tyre force"] = np.abs(b.tyre_force - a.tyre_force).max() / np.abs(
            a.tyre_force).max()
        print(f"   {label:<15} " + "  ".join(f"{k} {v:.1e}" for k, v in figures.items()))


if __name__ == "__main__":
    frequencies()
    statics()
    haunch()
    moving_force()
    damage()
    engines()
