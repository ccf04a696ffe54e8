"""Validation figures of the forward model (issue 2): prints what the tests assert.

Run ``python studies/forward_validation.py``. Each block names its reference:

1. Vehicle natural frequencies on rigid ground against paper Table 1 and the lab values (§2.2).
2. Bridge f1 against Table 2, and FE convergence of f1 to the closed form (n_elements).
3. Static mid-span deflection under a central point load against PL³/48EJ.
4. A constant force crossing the undamped beam against Frýba's modal series (α = v / 2 f1 L).
5. Observed order of the coupled Wilson-θ solution (half-car on span25, sinusoidal road) as the
   step halves, against a solution at 1/16 of the step.
"""

from __future__ import annotations

import numpy as np

from vbi.analytical import fryba_midspan_deflection, simply_supported_frequency
from vbi.bridge import Bridge
from vbi.integrators import wilson_theta
from vbi.parameters import load_bridge, load_vehicle, reference_values
from vbi.profiles import Profile
from vbi.scenario import Scenario
from vbi.solvers import simulate

#: Published vehicle frequencies [Hz] (Table 1, §2.2), from the models' [reference] tables.
PUBLISHED = {name: reference_values(name, "vehicle")["natural_frequencies"]
             for name in ("halfcar", "lab-v1", "lab-v2")}


def vehicles() -> None:
    print("1. vehicle frequencies [Hz] (computed / published, error %)")
    for name, published in PUBLISHED.items():
        computed = load_vehicle(name).natural_frequencies()
        cells = ", ".join(
            f"{c:.4f}/{p:.2f} ({100 * (c / p - 1):+.2f} %)" for c, p in zip(computed, published,
                                                                          strict=True)
        )
        print(f"   {name}: {cells}")


def bridges() -> None:
    print("2. bridge f1 [Hz] (computed / Table 2, error %)")
    for name in ("span15", "span25", "span35", "lab-beam"):
        bridge = load_bridge(name)
        f1 = bridge.natural_frequencies(1)[0]
        published = reference_values(name, "bridge").get("first_frequency")
        if published is None:
            print(f"   {name}: {f1:.4f} (no published value)")
        else:
            print(f"   {name}: {f1:.4f} / {published} ({100 * (f1 / published - 1):+.3f} %)")
    bridge = load_bridge("span25")
    exact = simply_supported_frequency(1, bridge.span, bridge.flexural_rigidity,
                                       bridge.mass_per_length)
    errors = []
    for n in (2, 4, 8, 16):
        coarse = Bridge(span=bridge.span, youngs_modulus=bridge.youngs_modulus,
                        second_moment=bridge.second_moment,
                        mass_per_length=bridge.mass_per_length,
                        damping_ratio=bridge.damping_ratio, n_elements=n)
        errors.append(coarse.natural_frequencies(1)[0] / exact - 1)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print("   span25 f1 FE error for 2/4/8/16 elements:",
          ", ".join(f"{e:.2e}" for e in errors), "; orders", np.round(orders, 2))


def static_deflection() -> None:
    bridge = load_bridge("span25")
    load = -1e5 * bridge.midspan_vector
    computed = np.linalg.solve(bridge.stiffness_matrix, load) @ bridge.midspan_vector
    exact = -1e5 * bridge.span**3 / (48 * bridge.flexural_rigidity)
    print(f"3. central point load on span25: {computed:.6e} m against PL³/48EJ {exact:.6e} m "
          f"({abs(computed / exact - 1):.1e} relative)")


def fryba() -> None:
    print("4. constant force over undamped span25 against Frýba (peak error, max history error"
          " / peak)")
    bridge = Bridge(span=25.0, youngs_modulus=3.5e10, second_moment=1.3901,
                    mass_per_length=18358.0, damping_ratio=0.0)
    f1 = bridge.natural_frequencies(1)[0]
    zero = np.zeros(bridge.n_free)
    for alpha in (0.05, 0.1, 0.2, 0.3, 0.5):
        speed = alpha * 2 * f1 * bridge.span
        dt = 1.0 / (2000.0 * f1)
        time = np.arange(int(bridge.span / speed / dt) + 1) * dt
        load = -1e5 * bridge.location_vector(speed * time)
        u, _, _ = wilson_theta(bridge.mass_matrix, np.zeros_like(bridge.mass_matrix),
                               bridge.stiffness_matrix, load, dt, zero, zero,
                               np.linalg.solve(bridge.mass_matrix, load[0]))
        computed = u @ bridge.midspan_vector
        expected = fryba_midspan_deflection(
            time, span=bridge.span, flexural_rigidity=bridge.flexural_rigidity,
            mass_per_length=bridge.mass_per_length, force=1e5, speed=speed)
        peak = np.min(computed) / np.min(expected) - 1
        history = np.max(np.abs(computed - expected)) / np.max(np.abs(expected))
        print(f"   α = {alpha:.2f} (v = {speed:6.1f} m/s): peak {100 * peak:+.3f} %, "
              f"history {100 * history:.3f} %")


def convergence() -> None:
    x = np.arange(0.0, 60.0 + 1e-9, 0.005)
    profile = Profile(x, 0.004 * np.sin(2 * np.pi * x / 3.0))

    def crossing(substeps: int) -> np.ndarray:
        scenario = Scenario(load_vehicle("halfcar"), load_bridge("span25"), profile, speed=22.0,
                            approach_length=10.0, fs=1000.0, substeps=substeps)
        response = simulate(scenario)
        return response.tyre_force

    reference = crossing(16)
    errors = [np.abs(crossing(s) - reference).max() for s in (1, 2, 4)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print("5. Wilson-θ tyre-force error at 1, 1/2, 1/4 ms [N]:",
          ", ".join(f"{e:.3g}" for e in errors), "; observed orders", np.round(orders, 2))


def main() -> int:
    vehicles()
    bridges()
    static_deflection()
    fryba()
    convergence()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
