"""Trim: Newton on the control-effectiveness matrix, against a mock with known trim, and on the
quasi-steady backend to the trim tolerances (1e-9 of the weight, 1e-9 m g c)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from derivatives import trim
from derivatives.trim import FORCE_TOLERANCE, MOMENT_TOLERANCE
from models import TrimError
from models.backends import BaseBackend, CycleLoads, QuasiSteadyBackend


class ControlMock(BaseBackend):
    """X, Z, M as smooth nonlinear functions of the three default controls of the first pair."""

    name = "control-mock"

    def __init__(self, dead=False):
        super().__init__()
        self.dead = dead

    def _evaluate(self, flyer, states):
        k = flyer.wings[0].kinematics
        phi, am, ad = k.mean_stroke_angle, 0.5 * (k.aoa_downstroke + k.aoa_upstroke), k.aoa_downstroke - k.aoa_upstroke
        W = flyer.weight
        X = W * (0.3 * ad + 0.05 * np.sin(am))
        Z = -W * (0.0 if self.dead else 2.0 * np.sin(am)) - W * 0.1
        M = W * 1e-3 * (np.sin(phi) - 0.02 + 0.1 * ad)
        n = len(states)
        F = np.tile([X, 0.0, Z], (n, 1))
        Mo = np.tile([0.0, M, 0.0], (n, 1))
        return CycleLoads(F, Mo, F[:, None], Mo[:, None])


def test_mock_trim_matches_closed_form(bee):
    r = trim(bee, ControlMock())
    # closed form: Z: 2 sin(am) + 0.1 = 1; X: ad = -0.05 sin(am)/0.3; M: sin(phi) = 0.02 - 0.1 ad
    am = math.asin(0.45)
    ad = -0.05 * math.sin(am) / 0.3
    phi = math.asin(0.02 - 0.1 * ad)
    assert np.allclose(r.values, [phi, am, ad], rtol=0, atol=1e-10)
    assert r.converged and r.iterations < 15


def test_trim_failure_raises_with_residuals(bee):
    with pytest.raises(TrimError) as info:
        trim(bee, ControlMock(dead=True))
    assert info.value.residual is not None and "did not converge" in str(info.value)
    assert isinstance(info.value, RuntimeError)


def test_quasi_steady_trim_tolerances(bee):
    r = trim(bee, QuasiSteadyBackend())
    W, c = bee.weight, bee.wings[0].mean_chord
    assert abs(r.residual["X"]) < FORCE_TOLERANCE * W
    assert abs(r.residual["Z"]) < FORCE_TOLERANCE * W
    assert abs(r.residual["M"]) < MOMENT_TOLERANCE * W * c
    # input untouched, trimmed flyer carries the controls
    assert r.flyer is not bee and bee.wings[0].kinematics.mean_stroke_angle == 0.0
    assert r.effectiveness.shape == (3, 3)


# typical dronefly values (R 11.4 mm, c 3.2 mm, 164 Hz, 107 deg, 100 mg) started at 85 deg angle of attack
_DRONEFLY_85 = [("mass = 175e-6", "mass = 100e-6"), ("pitch_inertia = 2.3e-9", "pitch_inertia = 4.6e-10"),
                ("body_angle = 57.5", "body_angle = 40.0"), ("length = 13.2e-3", "length = 11.4e-3"),
                ("mean_chord = 4.01e-3", "mean_chord = 3.2e-3"), ("r2 = 0.55\n", ""),
                ("root = [0.0, 0.0, -2.0e-3]", "root = [1.49e-3, 0.0, -1.25e-3]"), ("frequency = 155", "frequency = 164"),
                ("stroke_plane_angle = 6", "stroke_plane_angle = 0"), ("stroke_amplitude = 116", "stroke_amplitude = 107"),
                ("aoa_downstroke = 30", "aoa_downstroke = 85"), ("aoa_upstroke = 30", "aoa_upstroke = 85"),
                ("rotation_duration = 0.2", "rotation_duration = 0.25")]


def test_least_squares_fallback_trims_where_newton_stalls(bee_text, write_model, monkeypatch):
    """From 85 deg the effectiveness matrix is nearly singular and the capped Newton steps starve (the
    Newton loop alone gives up after 3 iterations); scipy's least squares takes over and the trim
    converges to the tolerances. It lands on the post-stall branch, which trim flags."""
    import importlib
    import warnings

    from models import load_model

    T = importlib.import_module("derivatives.trim")
    text = bee_text
    for a, b in _DRONEFLY_85:
        assert a in text
        text = text.replace(a, b, 1)
    flyer = load_model(write_model(text))
    with monkeypatch.context() as m:
        m.setattr(T, "_least_squares", lambda *a, **k: None)
        with pytest.raises(TrimError, match="no Newton step reduced the residual"):
            T.trim(flyer, "quasi-steady")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tr = T.trim(flyer, "quasi-steady")
    W, c = flyer.weight, flyer.wings[0].mean_chord
    assert abs(tr.residual["X"]) <= FORCE_TOLERANCE * W and abs(tr.residual["Z"]) <= FORCE_TOLERANCE * W
    assert abs(tr.residual["M"]) <= MOMENT_TOLERANCE * W * c
    assert any(issubclass(w.category, T.TrimWarning) and "post-stall" in str(w.message) for w in caught)


def test_normal_hover_trim_raises_no_post_stall_warning(bee):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        trim(bee, "quasi-steady")
