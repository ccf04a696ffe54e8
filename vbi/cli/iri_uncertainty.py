"""``--iri-threshold T1,T2,...`` of ``vbi identify``: IRI per segment with a 90 % interval and
the probability of exceeding each threshold, from posterior draws of the profile.

The draws come from the simulation smoother of the identification's prior
(:func:`vbi.identification.road.posterior_draws`): the identification's own when its method
draws them (the default, the Matérn-3/2 force prior; ``--method road``, ``latent``, ...: the
command then asks for :data:`vbi.identification.registry.DEFAULT_DRAWS`), otherwise a second
identification with ``--lam road-ml --method road`` on the same record (its mean profile is
reported beside; ``--lam matern-ml --method matern`` for a vehicle with damped contact
elements, which the road prior refuses).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from vbi.errors import ParameterError

__all__ = ["FILES", "LEVEL", "add_option", "iri_exceedance", "print_exceedance",
           "threshold_list"]

#: Probability of the central IRI interval.
LEVEL = 0.90
#: Files written when the option is given.
FILES = ("iri_exceedance.csv", "iri_exceedance.png")


def threshold_list(text: str) -> tuple[float, ...]:
    """``"2.7,3.5"`` -> (2.7, 3.5) [m/km]; every value > 0."""
    try:
        values = tuple(float(part) for part in str(text).split(",") if part.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected IRI thresholds [m/km] separated by commas (e.g. 2.7,3.5), got {text!r}"
        ) from None
    if not values or not all(np.isfinite(v) and v > 0.0 for v in values):
        raise argparse.ArgumentTypeError(
            f"IRI thresholds must be finite and > 0 m/km, got {text!r}")
    return values


def add_option(parser: argparse.ArgumentParser) -> None:
    """Add ``--iri-threshold`` to ``parser``."""
    parser.add_argument(
        "--iri-threshold", type=threshold_list, metavar="T1,T2",
        help="IRI thresholds [m/km]: report per segment the IRI's posterior mean, its "
             f"{100 * LEVEL:.0f} %% interval and P(IRI > T) from posterior draws of the "
             "profile (the method's prior; for dp and smoother the road prior, or the "
             "Matérn prior for damped contact elements), in "
             "iri_exceedance.csv and .png")


def _draws(identification: Any, measurement: Any, vehicle: Any, args: Any
           ) -> tuple[np.ndarray, str]:
    """The posterior draws of the profile (n_draws, n_samples, n_axles) [m] and where they
    come from: the identification's own, or a second identification's."""
    import vbi
    from vbi.identification.posterior import draws_of
    from vbi.identification.registry import DEFAULT_DRAWS

    try:
        return draws_of(identification), (f"the identification's prior: lam "
                                          f"{identification.lam_rule}, method "
                                          f"{identification.method}")
    except ParameterError:
        # the road prior needs tyres without damping; the Matérn-3/2 prior draws for damped
        # contact elements too (the laboratory vehicles)
        lam, method = (("road-ml", "road") if not np.any(vehicle.contact_damping != 0.0)
                       else ("matern-ml", "matern"))
        second = vbi.identify(measurement, vehicle, lam=lam, method=method,
                              initial_state=args.initial_state, draws=DEFAULT_DRAWS)
        return draws_of(second), (f"a second identification (method {identification.method} "
                                  f"has none): lam {lam}, method {method}")


def iri_exceedance(identification: Any, measurement: Any, vehicle: Any, args: Any,
                   paths: dict[str, Path]) -> tuple[list[dict[str, Any]], str]:
    """Write ``iri_exceedance.csv`` and ``.png`` (not with ``--no-plots``); return one row per
    axle and segment, and where the draws come from (:func:`_draws`)."""
    from vbi import io
    from vbi.cli.figures import pyplot
    from vbi.identification.posterior import iri_uncertainty

    draws, source = _draws(identification, measurement, vehicle, args)
    thresholds = args.iri_threshold
    rows: list[dict[str, Any]] = []
    results = []
    for axle in range(vehicle.n_axles):
        x = measurement.axle_positions[:, axle]
        try:
            result = iri_uncertainty(x, draws[:, :, axle], args.segment_length, thresholds,
                                     level=LEVEL)
        except ParameterError:
            continue  # the profile is shorter than one segment: nothing to report
        results.append((axle, result))
        for k in range(result.mean.size):
            rows.append({"axle": axle + 1, "start": float(result.starts[k]),
                         "end": float(result.ends[k]), "mean": float(result.mean[k]),
                         "lower": float(result.lower[k]), "upper": float(result.upper[k]),
                         **{f"p_above_{t:g}": float(result.exceedance[k, i])
                            for i, t in enumerate(thresholds)}})
    columns = {name: [row[name] for row in rows] for name in (rows[0] if rows else
                                                              {"axle": 0, "start": 0})}
    io.write_csv(paths["iri_exceedance.csv"], columns, force=args.force,
                 comments=[f"IRI [m/km] per {args.segment_length:g} m segment [start, end) [m]:"
                           f" posterior mean, {100 * LEVEL:.0f} % interval (lower, upper) and "
                           "P(IRI > T) for each threshold T, from posterior draws of the "
                           f"profile ({source})"])
    if args.no_plots:
        return rows, source
    plt = pyplot()
    figure, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for axle, result in results:
        middle = 0.5 * (result.starts + result.ends)
        axes[0].errorbar(middle, result.mean, yerr=[result.mean - result.lower,
                                                    result.upper - result.mean],
                         fmt="o", capsize=3, label=f"axle {axle + 1}")
        for i, t in enumerate(thresholds):
            axes[1].plot(middle, result.exceedance[:, i], "o-",
                         label=f"axle {axle + 1}, P(IRI > {t:g})")
    for t in thresholds:
        axes[0].axhline(t, color="0.5", linestyle="--", linewidth=0.8)
    axes[0].set_ylabel(f"IRI [m/km], {100 * LEVEL:.0f} % interval")
    axes[1].set_ylabel("exceedance probability")
    axes[1].set_xlabel("road coordinate of the segment's middle [m]")
    axes[1].set_ylim(-0.02, 1.02)
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(paths["iri_exceedance.png"], dpi=110)
    plt.close(figure)
    return rows, source


def print_exceedance(rows: list[dict[str, Any]], thresholds: tuple[float, ...],
                     source: str) -> None:
    """One line per axle and segment; ``source``: where the draws come from."""
    print(f"IRI per segment, {100 * LEVEL:.0f} % interval and exceedance probability "
          f"(posterior draws of {source}):")
    for row in rows:
        probabilities = ", ".join(f"P(>{t:g}) = {row[f'p_above_{t:g}']:.2f}" for t in thresholds)
        print(f"  axle {row['axle']} [{row['start']:7.1f}, {row['end']:7.1f}) m: IRI "
              f"{row['mean']:.2f} m/km [{row['lower']:.2f}, {row['upper']:.2f}]; {probabilities}")
