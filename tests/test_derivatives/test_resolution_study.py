"""The resolution study: each derivative once more with the backend's coarser copy, its relative change
reported and warned about above 1%, in the analysis result, its JSON document and its text report."""

from __future__ import annotations

import time
import warnings

import numpy as np
import pytest

from derivatives import NAMES, ResolutionStudyWarning, StepStudyWarning, estimate_derivatives
from models.backends import BaseBackend, CycleLoads
from models.backends.quasi_steady import QuasiSteadyBackend

# dimensional coefficients d(X, Z, M)/d(u, w, q) in SI of the mock, each above the estimator's floor of
# 1e-3 of its row's largest (below it a change is measured against that floor instead)
K = np.array([[-3.0e-4, 2.0e-5, -1.0e-6],
              [-4.0e-5, -3.0e-4, 2.0e-6],
              [1.0e-6, 1.3e-7, -1.5e-8]])


class GridMock(BaseBackend):
    """Exactly linear loads whose coefficients carry a discretisation error ``K (1 + c/n^2)``, as a
    second-order quadrature would; ``coarser()`` halves ``n``."""

    name = "grid-mock"
    resolution_study_by_default = True
    resolution_order = 2

    def __init__(self, n=16, c=1.0, can_coarsen=True):
        super().__init__()
        self.n, self.c, self.can_coarsen = n, c, can_coarsen

    def options(self):
        return {"n": self.n}

    def coarser(self):
        return GridMock(self.n // 2, self.c) if self.can_coarsen else None

    def _evaluate(self, flyer, states):
        x = np.array([[s.u, s.w, s.q] for s in states])
        lon = x @ (K * (1.0 + self.c / self.n**2)).T + np.array([0.0, -flyer.weight, 0.0])
        F = np.zeros((len(states), 3))
        Mo = np.zeros((len(states), 3))
        F[:, 0], F[:, 2], Mo[:, 1] = lon[:, 0], lon[:, 1], lon[:, 2]
        return CycleLoads(F, Mo, F[:, None], Mo[:, None])


def test_estimate_of_a_second_order_error(bee):
    n, c = 32, 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("error", ResolutionStudyWarning)  # the estimated error is 0.1%: no warning
        d = estimate_derivatives(bee, GridMock(n, c))
    # by hand: the change |K (1 + c/n^2) - K (1 + 4c/n^2)| / |K (1 + 4c/n^2)| for every entry ...
    change = 3 * c / n**2 / (1 + 4 * c / n**2)
    # ... and the mock's true relative error |K (1 + c/n^2) - K| / |K|, which Richardson's change/3 estimates
    true_error = c / n**2
    assert set(d.resolution_study) == set(NAMES)
    for k in NAMES:
        assert d.resolution["change_on_halving"][k] == pytest.approx(change, rel=1e-6), k  # linear loads: round-off
        assert d.resolution_study[k] == pytest.approx(change / 3, rel=1e-6), k
        # the estimate is right to the next order, 4 c / n^2 relative (0.4% here)
        assert d.resolution_study[k] == pytest.approx(true_error, rel=5 * c / n**2), k
    assert d.resolution["status"] == "computed" and d.resolution["order"] == 2
    assert "n 32 -> 16" in d.resolution["note"]
    assert d.resolution["coarser_options"] == {"n": 16}
    assert d.resolution["backend_evaluations"] == 6  # the six full-step states, once
    assert d.evaluations == 13  # the fine backend's count is not changed by the study


def test_without_an_order_the_change_itself(bee):
    class NoOrder(GridMock):
        resolution_order = None

    d = estimate_derivatives(bee, NoOrder(32, 1.0))
    assert d.resolution_study["X_u"] == pytest.approx(3 / 32**2 / (1 + 4 / 32**2), rel=1e-6)


def test_warns_above_one_percent(bee):
    # change 3 c/n^2/(1 + 4 c/n^2) = 15% at n = 4, estimate 5% for every derivative
    with pytest.warns(ResolutionStudyWarning, match="the resolution check estimates X_u off by 5.00%"):
        d = estimate_derivatives(bee, GridMock(4, 1.0))
    assert min(d.resolution_study.values()) > 0.01


def test_off_on_request_and_not_available(bee):
    d = estimate_derivatives(bee, GridMock(), resolution_study=False)
    assert d.resolution_study is None and d.resolution["status"] == "not run"
    assert "resolution_study=True" in d.resolution["note"]
    d = estimate_derivatives(bee, GridMock(can_coarsen=False))
    assert d.resolution_study is None and d.resolution["status"] == "not available"


def test_backend_default_decides():
    assert QuasiSteadyBackend.resolution_study_by_default is True
    from models.backends.uvlm import UVLMBackend

    assert UVLMBackend.resolution_study_by_default is False
    assert BaseBackend.resolution_study_by_default is False  # a third backend opts in explicitly


def test_uvlm_analysis_says_not_run_and_how(bee):
    """Without running the (minutes-long) uvlm backend: the estimator decides before any evaluation."""
    from models.backends.uvlm import UVLMBackend

    class Stub(GridMock):
        resolution_study_by_default = UVLMBackend.resolution_study_by_default

    d = estimate_derivatives(bee, Stub())
    assert d.resolution["status"] == "not run"
    assert "--resolution-study" in d.resolution["note"]


def test_quasi_steady_coarser_halves_both_grids():
    be = QuasiSteadyBackend(n_time=64, n_span=20, inflow="uniform")
    c = be.coarser()
    assert (c.n_time, c.n_span) == (32, 10)
    assert c.options()["inflow"] == "uniform"
    assert QuasiSteadyBackend(n_time=8, n_span=2).coarser() is None


@pytest.fixture(scope="module")
def analysis():
    from stability import analyze

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StepStudyWarning)
        return analyze("dragonfly")


def test_analysis_carries_the_study(analysis):
    d = analysis.derivatives
    assert set(d.resolution_study) == set(NAMES)
    assert all(np.isfinite(v) and v >= 0 for v in d.resolution_study.values())
    assert analysis.cost["resolution_study"]["backend_evaluations"] == 6


def test_json_and_text_show_it(analysis):
    from reports.jsondoc import analysis_document
    from reports.text import analysis_text

    doc = analysis_document(analysis)["derivatives"]
    assert doc["resolution_study"] == analysis.derivatives.resolution_study
    assert doc["resolution"]["status"] == "computed"
    assert doc["resolution"]["coarser_options"]["n_time"] == analysis.backend_options["n_time"] // 2
    text = analysis_text(analysis)
    assert "resolution study: computed: estimated relative error" in text
    header = next(line for line in text.splitlines() if line.split()[:1] == ["nondim"])
    assert header.split()[-1] == "resolution"


def test_coarse_backend_warns(bee):
    """Four blade elements and 16 time steps are far from converged (docs/physics.md, Resolution):
    halving them must move some derivative by more than 1%."""
    from derivatives import trim

    be = QuasiSteadyBackend(n_time=16, n_span=4)
    tr = trim(bee, be)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", StepStudyWarning)  # so coarse a grid fails the step study too
        with pytest.warns(ResolutionStudyWarning):
            estimate_derivatives(tr.flyer, be)


def test_cost_under_thirty_percent_of_the_analysis():
    """The study runs by default for the quasi-steady backend only because it is cheap: at most 30% of
    an analysis (best of three, so a busy machine does not decide)."""
    from stability import analyze

    ratios = []
    for _ in range(3):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            r = analyze("dragonfly", QuasiSteadyBackend())
            total = time.perf_counter() - t0
        ratios.append(r.derivatives.resolution["wall_s"] / total)
    assert min(ratios) < 0.30
