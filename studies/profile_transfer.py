"""Which road wavelengths the identified profile loses, and whether the posterior draws put
them back (issue 16: the IRI's speed bias and the IRI intervals' coverage).

For the half-car on span 25 m (the uncertainty study's crossings: Wilson-θ data, 1000 Hz,
SNR 20 dB, 100 m approach) at 10, 20, 22 and 30 m/s on class A (see :data:`CLASSES`), the
rear wheel's profile on the approach is identified with GCV (random-walk prior, the default)
and with the Matérn-3/2 force prior (with its 200 posterior draws). Spectra in road
coordinate (Welch, Hann windows of 12.5 m, linear detrend, averaged over the seeds):

- gain ``Re S_ît(n) / S_tt(n)`` (cross spectrum summed over seeds): how much of the true
  profile at wavenumber ``n`` [cycles/m] the identified mean carries (1: all; 0: lost);
- the wavelength ``λ_½`` at which the gain first falls under ½ (from long to short, down to
  :data:`MIN_WAVELENGTH`; NaN: it never does), and the time frequency
  ``f_½ = v / λ_½`` [Hz] at which the wheel meets it (a cut-off fixed in time gives the same
  ``f_½`` at every speed; one fixed in space, the same ``λ_½``);
- power ratios in the IRI-relevant band 1.3–30 m (wavelengths the golden car responds to):
  identified mean / truth and posterior draws / truth (draws that restore the lost power give
  a ratio near 1; the IRI of a draw weighs that power);
- the IRI error these spectra predict (the square root of the ratio of IRI-weighted powers,
  :func:`iri_weight`: the golden car's gain at 80 km/h) beside the IRI error measured on the
  same profiles (seed-summed IRIs), for the identified mean and for the draws.

Usage: ``python studies/profile_transfer.py [N_SEEDS]`` (default 4; about 40 s of CPU per
crossing and seed on the development machine).
"""

from __future__ import annotations

import sys
import time

import numpy as np
from scipy.signal import csd, welch

from vbi.identification.posterior import draws_of
from vbi.identification.registry import DEFAULT_DRAWS
from vbi.metrics import iri
from vbi.metrics.iri import GOLDEN_CAR, IRI_BASE_LENGTH, IRI_SPEED
from vbi.profiles import Profile
from vbi.study.cases import UncertaintyCase, crossing_of

SPEEDS = (10.0, 20.0, 22.0, 30.0)
#: One class: with the noise stated as an SNR the chain on the approach is linear and nearly
#: scale-free in the roughness amplitude (only the bridge's static response, a small part of
#: the signal the SNR is taken of, does not scale), so class C (the same seeds, 4× the
#: amplitude of A) gives the same rows to the printed digits (checked with
#: ``CLASSES = ("A", "C")``).
CLASSES = ("A",)
#: Welch segment length [m].
SEGMENT = 12.5
#: Shortest wavelength searched for the gain's half-point [m]: the 0.24 m tyre-patch average
#: of the true profile has its first zero at 0.24 m, below which the truth has no power.
MIN_WAVELENGTH = 0.3
#: Wavelength band of the power ratios [m].
BAND = (1.3, 30.0)


def iri_weight(n: np.ndarray) -> np.ndarray:
    """Squared gain [1/m²] from profile elevation at wavenumber ``n`` [cycles/m] to the golden
    car's rectified quantity ``(ż_s − ż_u) / V`` [m/m], through the slope's 0.25 m moving
    average: the share of each wavenumber's power in the IRI (module docstring). Heights and
    the car's displacements positive up; ``V`` = 80 km/h (Sayers 1995)."""
    k1, k2, c, mu = (GOLDEN_CAR[key] for key in ("k1", "k2", "c", "mu"))
    omega = 2.0 * np.pi * n * IRI_SPEED  # [rad/s]
    s = 1j * omega
    # z_s'' = −c(ż_s − ż_u) − k2(z_s − z_u);  µ z_u'' = c(ż_s − ż_u) + k2(z_s − z_u) − k1(z_u − y)
    a11, a12 = s**2 + c * s + k2, -(c * s + k2)
    a21, a22 = -(c * s + k2), mu * s**2 + c * s + k2 + k1
    det = a11 * a22 - a12 * a21
    z_s, z_u = -a12 * k1 / det, a11 * k1 / det
    average = np.sinc(n * IRI_BASE_LENGTH)  # moving average of the slope (np.sinc: sin πx/πx)
    return np.abs(s * (z_s - z_u) / IRI_SPEED * average) ** 2


def spectra(x: np.ndarray, truth: np.ndarray, mean: np.ndarray, draws: np.ndarray | None
            ) -> dict[str, np.ndarray]:
    """Welch spectra in road coordinate of the truth, the identified mean and the draws."""
    step = float(np.mean(np.diff(x)))
    fs, nper = 1.0 / step, int(round(SEGMENT / step))
    options = {"fs": fs, "nperseg": nper, "detrend": "linear"}
    n, s_tt = welch(truth, **options)
    _, s_ii = welch(mean, **options)
    _, s_it = csd(mean, truth, **options)
    out = {"n": n, "tt": s_tt, "ii": s_ii, "it": s_it}
    if draws is not None:
        out["dd"] = np.mean([welch(d, **options)[1] for d in draws], axis=0)
    return out


def main(n_seeds: int = 4) -> None:
    variants = {"gcv": {"lam": "gcv", "method": "smoother"},
                "matern": {"lam": "matern-ml", "method": "matern", "draws": DEFAULT_DRAWS}}
    rows = []
    started, cpu = time.perf_counter(), time.process_time()
    for road_class in CLASSES:
        for speed in SPEEDS:
            sums: dict[str, dict[str, np.ndarray]] = {}
            for seed in range(n_seeds):
                case = UncertaintyCase(road_class=road_class, speed=speed, profile_seed=seed,
                                       noise_seed=seed)
                base = crossing_of(case).run()
                for name, options in variants.items():
                    result = base.with_identification(**options)
                    identified = result.identification
                    x_a, x_b = result.scored_range()
                    x = result.measurement.axle_positions[:, -1]
                    on = (x >= x_a) & (x <= x_b)
                    truth = result.truth("contact_displacement")[on, -1]
                    mean = identified.contact_displacement[on, -1]
                    draws = (draws_of(identified)[:, on, -1]
                             if "contact_displacement_draws" in identified.info else None)
                    s = spectra(x[on], truth, mean, draws)
                    s["iri"] = np.array([
                        iri(Profile(x[on], truth)), iri(Profile(x[on], mean)),
                        np.mean([iri(Profile(x[on], d)) for d in draws])
                        if draws is not None else np.nan])
                    total = sums.setdefault(name, {"n": s["n"]} | {
                        k: np.zeros_like(v) for k, v in s.items() if k != "n"})
                    for key, value in s.items():
                        if key != "n":  # the wavenumbers are the same for every seed
                            total[key] += value
            for name, s in sums.items():
                n = s["n"][1:]
                gain = np.real(s["it"][1:]) / s["tt"][1:]  # seed-summed: noise averages out
                wavelength = 1.0 / n
                # from long to short wavelengths, the first at which the gain falls below ½
                # (searched down to MIN_WAVELENGTH, where the true profile still has power)
                lost = np.nonzero((gain < 0.5) & (wavelength >= MIN_WAVELENGTH))[0]
                lam_half = wavelength[lost[0]] if lost.size else np.nan
                band = (wavelength >= BAND[0]) & (wavelength <= BAND[1])
                mean_ratio = np.sum(s["ii"][1:][band]) / np.sum(s["tt"][1:][band])
                draw_ratio = (np.sum(s["dd"][1:][band]) / np.sum(s["tt"][1:][band])
                              if "dd" in s else np.nan)
                weight = iri_weight(n)
                # IRI ∝ the rms of the golden car's response for a Gaussian profile, so the
                # ratio of IRI-weighted powers predicts the IRI ratio squared
                predicted = np.sqrt(np.sum(weight * s["ii"][1:]) / np.sum(weight * s["tt"][1:]))
                predicted_draws = (np.sqrt(np.sum(weight * s["dd"][1:])
                                           / np.sum(weight * s["tt"][1:])) if "dd" in s
                                   else np.nan)
                measured = s["iri"][1] / s["iri"][0]
                measured_draws = s["iri"][2] / s["iri"][0]
                short = (wavelength >= BAND[0]) & (wavelength <= 4.0)
                short_mean = np.sum(s["ii"][1:][short]) / np.sum(s["tt"][1:][short])
                short_draw = (np.sum(s["dd"][1:][short]) / np.sum(s["tt"][1:][short])
                              if "dd" in s else np.nan)
                rows.append((road_class, speed, name, lam_half, speed / lam_half, mean_ratio,
                             draw_ratio, short_mean, short_draw, 100 * (predicted - 1),
                             100 * (measured - 1), 100 * (predicted_draws - 1),
                             100 * (measured_draws - 1)))
                print(f"class {road_class} {speed:g} m/s {name}: λ½ {lam_half:.2f} m "
                      f"(f½ = {speed / lam_half:.1f} Hz); power 1.3–30 m mean/truth "
                      f"{mean_ratio:.3f}, draws/truth {draw_ratio:.3f}; 1.3–4 m mean/truth "
                      f"{short_mean:.3f}, draws/truth {short_draw:.3f}", flush=True)
    print("\n| class | speed [m/s] | prior | λ½ [m] | f½ = v/λ½ [Hz] | power 1.3–30 m: "
          "mean / truth | draws / truth | power 1.3–4 m: mean / truth | draws / truth | "
          "IRI error of the mean, predicted from the spectra [%] | measured [%] | "
          "IRI error of the draws (mean), predicted [%] | measured [%] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]:g} | {r[2]} | {r[3]:.2f} | {r[4]:.1f} | {r[5]:.3f} | "
              f"{r[6]:.3f} | {r[7]:.3f} | {r[8]:.3f} | {r[9]:+.2f} | {r[10]:+.2f} | "
              f"{r[11]:+.2f} | {r[12]:+.2f} |")
    print(f"\n{n_seeds} seed(s): {time.perf_counter() - started:.0f} s wall, "
          f"{time.process_time() - cpu:.0f} s CPU")


if __name__ == "__main__":
    main(*(int(sys.argv[1]),) if len(sys.argv) > 1 else ())
