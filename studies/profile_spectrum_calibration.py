"""Posterior spread against the actual error of the profile, wavelength band by wavelength band.

The IRI intervals come from posterior draws of the profile; where the draws' spread differs
from the identified mean's actual error, the draws' IRI sits off the truth. For ``--seeds``
crossings of the uncertainty study (span 25, ``--road-class``, ``--speed``; Wilson-θ data with
the study's step, SNR 20 dB) and one prior (``--variant``: ``matern`` or ``matern-shared``, 200
draws), the script takes the rear wheel's chord-referenced profile on the approach and prints,
per band of wavelength, the ratio of the draws' power about the mean (100 draws) to the power
of the mean's error (truth − mean), both Hann-windowed periodograms summed over the band: 1 is
calibrated, above 1 the draws spread more than the error (geometric mean over the crossings,
and each crossing's); then the IRI of the truth, of the mean and the mean IRI of the draws.
``--channels``: one noise variance for both channels (``one``, the Matérn default's noise
model, and the shared road's until session 13), each channel weighted by its true noise
(``true``) or by its noise from second differences (``estimated``: the shared road's own
since session 13), by the weighting of ``studies/channel_weights.py`` (the shared road's own
switched off).

    python studies/profile_spectrum_calibration.py [--variant matern-shared] [--speed 30]
        [--road-class A] [--seeds 4] [--channels one] [--node-spacing M]
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import sys
from pathlib import Path
from unittest import mock

import numpy as np

from vbi.identification.posterior import draws_of
from vbi.metrics import iri
from vbi.profiles import Profile, remove_chord
from vbi.study.cases import UNCERTAINTY_VARIANTS, crossing_of
from vbi.study.uncertainty import crossing_case

#: Band edges [m] of wavelength.
EDGES = (0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 100.0)
#: Draws whose spread is measured, and draws asked of the identification.
SPREAD_DRAWS = 100
DRAWS = 200


def _chord(x: np.ndarray, w: np.ndarray, on: np.ndarray) -> np.ndarray:
    """``w`` [m] on the samples ``on`` less its chord between their ends."""
    return remove_chord(x, w, x[on][0], x[on][-1])[on]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", default="matern-shared", choices=("matern", "matern-shared"))
    parser.add_argument("--speed", type=float, default=30.0, help="[m/s] (default 30)")
    parser.add_argument("--road-class", default="A", help="ISO 8608 class (default A)")
    parser.add_argument("--seeds", type=int, default=4, help="crossings (default 4)")
    parser.add_argument("--channels", default="one", choices=("one", "true", "estimated"),
                        help="the channels' noise model (default one variance)")
    parser.add_argument("--node-spacing", type=float, default=None,
                        help="the shared road's node spacing [m] (default the package's "
                             "NODE_SPACING; 0: a node a sample)")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds must be >= 1, got {args.seeds}")
    if args.node_spacing is not None and not args.node_spacing >= 0.0:
        parser.error(f"--node-spacing must be >= 0 [m], got {args.node_spacing}")
    from vbi.identification import shared_road

    spacing = shared_road.NODE_SPACING if args.node_spacing is None else args.node_spacing
    with _channels(args.channels), mock.patch.object(shared_road, "NODE_SPACING", spacing):
        return _run(args)


@contextlib.contextmanager
def _channels(way: str):
    """The identification with one noise variance, or with the channels weighted by
    ``studies/channel_weights.py`` (the shared road's own weighting off)."""
    import vbi.identification
    from vbi.identification import orchestrator, shared_road

    with contextlib.ExitStack() as stack:
        stack.enter_context(mock.patch.object(shared_road, "WEIGH_CHANNELS", False))
        if way != "one":
            sys.path.insert(0, str(Path(__file__).resolve().parent))
            import channel_weights

            stack.enter_context(mock.patch.object(
                vbi.identification, "identify", channel_weights._weighted(
                    vbi.identification.identify, orchestrator.vehicle_state_space,
                    "oracle" if way == "true" else "estimated")))
        yield


def _run(args: argparse.Namespace) -> int:
    lam, method = UNCERTAINTY_VARIANTS[args.variant]
    edges = np.asarray(EDGES)
    ratios = []
    for seed in range(args.seeds):
        case = crossing_case(args.road_class, 25, seed, args.speed, variants=(args.variant,))
        crossing = crossing_of(case)
        crossing = dataclasses.replace(crossing, identification={
            **crossing.identification, "lam": lam, "method": method, "draws": DRAWS})
        result = crossing.run()
        x = result.measurement.axle_positions[:, -1]
        x_a, x_b = result.scored_range()
        on = (x >= x_a) & (x <= x_b)
        truth = result.truth("contact_displacement")[:, -1]
        mean = result.identification.contact_displacement[:, -1]
        draws = draws_of(result.identification)[:SPREAD_DRAWS, :, -1]

        error = _chord(x, truth, on) - _chord(x, mean, on)
        spread = np.array([_chord(x, w, on) - _chord(x, mean, on) for w in draws])
        window = np.hanning(error.size)
        frequency = np.fft.rfftfreq(error.size, float(np.mean(np.diff(x[on]))))  # [1/m]
        error_power = np.abs(np.fft.rfft(error * window)) ** 2
        spread_power = np.mean(np.abs(np.fft.rfft(spread * window, axis=1)) ** 2, axis=0)
        row = []
        for short, long in zip(edges[:-1], edges[1:], strict=True):
            band = (frequency > 1.0 / long) & (frequency <= 1.0 / short)
            row.append(spread_power[band].sum() / error_power[band].sum())
        ratios.append(row)
        print(f"seed {seed}: IRI of the truth {iri(Profile(x[on], truth[on])):.4f}, of the mean "
              f"{iri(Profile(x[on], mean[on])):.4f}, of the draws (mean) "
              f"{np.mean([iri(Profile(x[on], w[on])) for w in draws]):.4f} m/km", flush=True)
    ratios = np.array(ratios)
    print(f"{args.variant}, span 25, class {args.road_class}, {args.speed:g} m/s, channels "
          f"{args.channels}: wavelength band [m], draws' power about the mean / the mean's "
          "error power")
    for (short, long), column in zip(zip(edges[:-1], edges[1:], strict=True), ratios.T,
                                     strict=True):
        print(f"{short:5.2f}–{long:5.1f}  {np.exp(np.mean(np.log(column))):6.2f}   "
              f"{np.array2string(column, precision=2)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
