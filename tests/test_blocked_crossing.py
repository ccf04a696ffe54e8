"""The Wilson-θ crossing built a block of steps at a time equals the one-block crossing.

``vbi.solvers.wilson`` builds the contact geometry, load and coupling of a block of steps
at a time (``vbi.integrators.wilson_theta_blocked``), and ``vbi.coupling.build_response``
evaluates the wheels' shape functions a block of samples at a time, so that the memory of a
long record is bounded by a block. The reference here is the same crossing with one block.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

import vbi.coupling
import vbi.solvers.wilson
from vbi import Scenario
from vbi.solvers import simulate

FIELDS = ("tyre_force", "vehicle_displacement", "vehicle_velocity", "vehicle_acceleration",
          "sensor_acceleration", "bridge_displacement", "bridge_dofs", "bridge_velocity",
          "bridge_acceleration", "road_height", "axle_positions")

SCENARIOS = {
    "halfcar-span15": lambda: Scenario.from_names(
        "halfcar", "span15", road_class="C", seed=2, approach_length=3.0),
    "truck3-rigid-substeps": lambda: dataclasses.replace(Scenario.from_names(
        "truck3", None, road_class="B", seed=4, distance=12.0, fs=500.0), substeps=3),
    "halfcar-braking-span2x20": lambda: Scenario.from_names(
        "halfcar", "span2x20", road_class="A", seed=1, approach_length=2.0, distance=10.0,
        acceleration=-2.0),
}


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_crossing_in_small_blocks_equals_one_block(name, monkeypatch):
    scenario = SCENARIOS[name]()
    n_steps = (scenario.n_samples - 1) * scenario.substeps
    monkeypatch.setattr(vbi.solvers.wilson, "steps_per_block", lambda n, rank: n_steps)
    monkeypatch.setattr(vbi.coupling, "BLOCK_BYTES", 2**40)  # every sample in one block
    one_block = simulate(scenario, solver="wilson")
    blocks = []
    monkeypatch.setattr(vbi.solvers.wilson, "steps_per_block",
                        lambda n, rank: blocks.append(n) or 37)
    # blocks of build_response's shape functions: 11 samples (8 B x 4 arrays x n_b x n_axles)
    monkeypatch.setattr(vbi.coupling, "BLOCK_BYTES",
                        11 * 32 * (scenario.bridge.n_free if scenario.bridge else 1)
                        * scenario.vehicle.n_axles)
    blocked = simulate(scenario, solver="wilson")
    assert blocks and n_steps > 3 * 37  # the crossing did run in several blocks
    for field in FIELDS:
        reference = getattr(one_block, field)
        if reference.size == 0:  # no bridge
            assert getattr(blocked, field).shape == reference.shape
            continue
        # same arithmetic per step; BLAS products over a block's rows may round differently
        # with the number of rows (ulp level: measured <= 3e-15 of the largest value for the
        # vehicle, 3e-14 for the bridge displacements), and the recursion carries it on; the
        # bridge acceleration carries it most, amplified by the beam's highest modes (measured
        # 2.2e-12 and 2.8e-12 on an AMD EPYC with OpenBLAS 0.3.31 in session 10, below 1e-12 on the
        # machine the test was written on)
        tol = 1e-11 if field == "bridge_acceleration" else 1e-12
        assert_allclose(getattr(blocked, field), reference, rtol=0,
                        atol=tol * np.abs(reference).max(), err_msg=field)
