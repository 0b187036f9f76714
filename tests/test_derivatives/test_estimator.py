"""Derivative estimator on mock backends with known loads (architecture.md: the estimator must return
a linear backend's coefficients, with the error of a cubic term falling as the square of the step)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from derivatives import DEFAULT_STEP, ReferenceScales, StepStudyWarning, estimate_derivatives
from models.backends import BaseBackend, CycleLoads

ROUND_OFF = 1e-9  # relative error of a central difference of exactly linear loads

# dimensional coefficients d(X, Z, M)/d(u, w, q) in SI
K = np.array([[-3.0e-4, 2.0e-5, -1.0e-6],
              [-4.0e-5, -3.0e-4, 2.0e-7],
              [1.0e-6, 1.3e-7, -1.5e-8]])


class LinearMock(BaseBackend):
    """Loads = base + K @ (u, w, q) + cubic * (u^3, w^3, q^3) (per row); counts batched calls."""

    name = "linear-mock"

    def __init__(self, cubic=0.0, quadratic=0.0):
        super().__init__()
        self.cubic, self.quadratic, self.calls = cubic, quadratic, 0

    def _evaluate(self, flyer, states):
        self.calls += 1
        x = np.array([[s.u, s.w, s.q] for s in states])
        lon = x @ K.T + self.cubic * x**3 @ np.ones((3, 3)) + self.quadratic * x**2 @ np.ones((3, 3))
        lon = lon + np.array([0.0, -flyer.weight, 0.0])
        F = np.zeros((len(states), 3))
        Mo = np.zeros((len(states), 3))
        F[:, 0], F[:, 2], Mo[:, 1] = lon[:, 0], lon[:, 1], lon[:, 2]
        return CycleLoads(F, Mo, F[:, None], Mo[:, None])


def test_linear_backend_coefficients_to_round_off(bee):
    be = LinearMock()
    d = estimate_derivatives(bee, be)
    assert be.calls == 1  # one batched call
    assert be.evaluations <= 13  # base + six perturbed + six for the step study
    got = d.matrix("dimensional")
    assert np.allclose(got, K, rtol=ROUND_OFF, atol=0)
    # nondimensional by docs/axes-and-scales.md, computed here by hand
    s = ReferenceScales.from_flyer(bee)
    rho, U, S, c, tw = s.air_density, s.U_ref, s.S_ref, s.c_ref, s.t_ref
    assert np.isclose(d.nondimensional["X_u"], K[0, 0] / (rho * U * S / 2), rtol=ROUND_OFF)
    assert np.isclose(d.nondimensional["X_q"], K[0, 2] / (rho * U**2 * S * tw / 2), rtol=ROUND_OFF)
    assert np.isclose(d.nondimensional["M_u"], K[2, 0] / (rho * U * S * c / 2), rtol=ROUND_OFF)
    assert np.isclose(d.nondimensional["M_q"], K[2, 2] / (rho * U**2 * S * c * tw / 2), rtol=ROUND_OFF)
    assert max(d.step_study.values()) < 1e-6


def test_quadratic_term_cancels_in_central_differences(bee):
    d = estimate_derivatives(bee, LinearMock(quadratic=1e-3))
    assert np.allclose(d.matrix("dimensional"), K, rtol=1e-7)


def test_cubic_error_falls_with_square_of_step(bee):
    """A cubic term c x^3 gives a central-difference error c h^2 in dimensional step h: halving the
    step quarters it."""
    cubic = 1e-4
    errs = []
    for step in (0.04, 0.02, 0.01):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", StepStudyWarning)
            d = estimate_derivatives(bee, LinearMock(cubic=cubic), step=step)
        errs.append(abs(d.dimensional["X_u"] - K[0, 0]))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.allclose(ratios, 4.0, rtol=1e-4)
    s = ReferenceScales.from_flyer(bee)
    assert np.isclose(errs[-1], cubic * (0.01 * s.U_ref) ** 2, rtol=1e-4)


def test_step_study_warns_above_one_percent(bee):
    with pytest.warns(StepStudyWarning, match="halving the step"):
        estimate_derivatives(bee, LinearMock(cubic=10.0), step=0.2)


def test_steps_do_not_vanish_at_hover(bee):
    from derivatives import perturbation_states

    s = ReferenceScales.from_flyer(bee)
    states = perturbation_states(s, DEFAULT_STEP)
    assert len(states) == 13
    assert np.isclose(abs(states[1].u), DEFAULT_STEP * s.U_ref)
    assert np.isclose(abs(states[5].q), DEFAULT_STEP / s.t_ref)
