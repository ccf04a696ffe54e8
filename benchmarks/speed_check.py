"""Speed factor found from the record itself (``vbi.track.speed_error``), issue 15.

A half-car crosses 100 m of a class C road (seed 4, no bridge) at 20 m/s, 1000 Hz, 20 dB. The
record is identified with a stated speed that is right, 3 % low and 3 % high; the front and
rear identified profiles are cross-correlated and the factor true / stated is printed with
its uncertainty, beside the true factor.

    python benchmarks/speed_check.py
"""

from __future__ import annotations

import vbi
from vbi import track

TRUE_SPEED = 20.0


def main() -> None:
    result = vbi.Crossing.from_names("halfcar", None, road_class="C", seed=4, speed=TRUE_SPEED,
                                     approach_length=100.0).run()
    measurement, vehicle = result.measurement, result.crossing.scenario.vehicle
    print("stated [m/s]  true/stated  found            found - true  stretches")
    for factor in (1.0, 1.03, 1.0 / 1.03):
        stated = vbi.Measurement.from_start(
            measurement.signals, fs=measurement.fs, speed=TRUE_SPEED / factor,
            sensors=measurement.sensors, axle_offsets=vehicle.axle_offsets)
        identification = vbi.identify(stated, vehicle)
        front, rear = identification.profile(0), identification.profile(1)
        found = track.speed_error(front.x, front.z, rear.x, rear.z, vehicle.axle_spacing)
        print(f"{TRUE_SPEED / factor:12.3f}  {factor:11.5f}  {found.factor:.5f} ± "
              f"{found.std:.5f}  {found.factor - factor:+12.5f}  {found.stretches:9d}")


if __name__ == "__main__":
    main()
