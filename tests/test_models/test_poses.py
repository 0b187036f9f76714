"""One or more known wing poses per converted source (docs/axes-and-scales.md: 'a test checks one known wing
pose per converted source'). The expected angles in tests/data/poses/poses.toml were computed by hand
from each paper's own formula or table and converted to flapstab's convention (see its README)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from models import load_model

POSES = tomllib.loads((Path(__file__).parents[1] / "data" / "poses" / "poses.toml").read_text())["pose"]
# the hand values are rounded to 1e-4 deg
POSE_TOLERANCE_DEG = 2e-3


@pytest.mark.parametrize("pose", POSES, ids=[f"{p['model']}-{p['wing']}-{p['t_over_T']}" for p in POSES])
def test_known_pose(pose):
    flyer = load_model(pose["model"])
    kin = flyer.wings[pose["wing"]].kinematics
    tau = np.array([pose["t_over_T"] + kin.phase / (2 * math.pi)])
    got = {"positional": kin.positional(tau)[0][0], "pitch": kin.pitch(tau)[0][0], "deviation": kin.deviation(tau)[0][0]}
    for key in ("positional", "pitch", "deviation"):
        if key in pose:
            assert abs(math.degrees(got[key]) - pose[key]) < POSE_TOLERANCE_DEG, (key, math.degrees(got[key]), pose[key])


def test_every_converted_source_has_a_pose():
    assert {p["model"] for p in POSES} >= {"sympetrum", "hawkmoth", "pantala"}


@pytest.mark.parametrize("name", ["dragonfly", "sympetrum", "hawkmoth", "pantala", "pantala-escape"])
def test_builtin_trims(name):
    """Every built-in model trims with the quasi-steady backend to the trim tolerances."""
    from derivatives import trim
    from derivatives.trim import FORCE_TOLERANCE, MOMENT_TOLERANCE

    flyer = load_model(name)
    r = trim(flyer)
    W, c = flyer.weight, flyer.wings[0].mean_chord
    assert abs(r.residual["X"]) < FORCE_TOLERANCE * W and abs(r.residual["Z"]) < FORCE_TOLERANCE * W
    assert abs(r.residual["M"]) < MOMENT_TOLERANCE * W * c


@pytest.mark.parametrize("name", ["dragonfly", "sympetrum", "hawkmoth", "pantala", "pantala-escape"])
def test_builtin_resolution_converged(name):
    """Doubling time steps and span elements changes the trimmed cycle-average loads by < 0.1%."""
    from derivatives import trim
    from models import HOVER
    from models.backends import QuasiSteadyBackend

    tr = trim(load_model(name))
    base = QuasiSteadyBackend()
    fine = QuasiSteadyBackend(n_time=2 * base.n_time, n_span=2 * base.n_span)
    a = base.evaluate(tr.flyer, [HOVER])
    b = fine.evaluate(tr.flyer, [HOVER])
    W = tr.flyer.weight
    assert np.max(np.abs(a.force - b.force)) < 1e-3 * W
    assert np.max(np.abs(a.moment - b.moment)) < 1e-3 * W * tr.flyer.wings[0].mean_chord
