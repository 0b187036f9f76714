"""The quasi-steady backend's default resolution gives every built-in model's derivatives within 0.5% of a
grid four times finer in n_time and n_span (each grid with its own trim)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from derivatives import NAMES, estimate_derivatives, trim
from models import builtin_models, load_model
from models.backends.quasi_steady import QuasiSteadyBackend

#: the criterion the defaults were chosen for (docs/physics.md, Resolution): an error of 0.5% in a
#: derivative moves the modes by well under a percent, below what the averaged model can claim
TOLERANCE = 0.005
#: a derivative smaller than a tenth of its row's largest is held to 0.5% of that tenth: its own
#: relative error says nothing about the modes (the bumblebee's Z_q is 1e-3 of its Z_w)
ROW_FLOOR = 0.1


def _derivatives(name, backend):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tr = trim(load_model(name), backend)
        d = estimate_derivatives(tr.flyer, backend, resolution_study=False)
    return np.array([d.nondimensional[k] for k in NAMES])


@pytest.mark.slow
@pytest.mark.parametrize("name", builtin_models())
def test_defaults_within_half_a_percent_of_four_times_finer(name):
    base = QuasiSteadyBackend()
    fine = QuasiSteadyBackend(n_time=4 * base.n_time, n_span=4 * base.n_span, allow_large=True)
    d, ref = _derivatives(name, base), _derivatives(name, fine)
    row = np.repeat(np.max(np.abs(ref.reshape(3, 3)), axis=1), 3)
    err = np.abs(d - ref) / np.maximum(np.abs(ref), ROW_FLOOR * row)
    assert err.max() < TOLERANCE, dict(zip(NAMES, err.round(5)))


def test_row_floor_is_what_the_docs_use():
    """The generated table of docs/physics.md measures with the same floor and criterion."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "docs" / "scripts" / "convergence.py"
    spec = importlib.util.spec_from_file_location("convergence_doc", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert (mod.ROW_FLOOR, mod.TOLERANCE) == (ROW_FLOOR, TOLERANCE)
    assert set(mod.SECTIONS) == {"convergence"}
