"""Dynamic similarity of the whole pipeline (trim, derivatives, modes): the quasi-steady model has no
Reynolds-number dependence, so scaling lengths by k, time by 1/s, mass by k^3, inertia by k^5 and
gravity by k s^2 leaves m+, Iy+, g+, every nondimensional derivative and every eigenvalue per wingbeat
unchanged. A property test in the units of the flyer (docs/axes-and-scales.md, 004 eqs. 2-3)."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from stability import analyze

SIMILARITY_TOLERANCE = 1e-6  # trim converges to 1e-9 and derivatives carry ~1e-9/h round-off


def _scaled(flyer, k, s):
    wings = tuple(replace(w, length=w.length * k, mean_chord=w.mean_chord * k,
                          root=tuple(x * k for x in w.root)) for w in flyer.wings)
    body = replace(flyer.body, mass=flyer.body.mass * k**3, pitch_inertia=flyer.body.pitch_inertia * k**5)
    env = replace(flyer.environment, gravity=flyer.environment.gravity * k * s**2)
    return replace(flyer, wings=wings, body=body, environment=env, frequency=flyer.frequency * s)


@settings(max_examples=4, deadline=None)
@given(k=st.floats(0.05, 20.0), s=st.floats(0.1, 10.0))
def test_similarity_of_modes(k, s):
    from models import load_model

    flyer = load_model("dragonfly")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = analyze(flyer)
        b = analyze(_scaled(flyer, k, s))
    for name in ("m_plus", "Iy_plus", "g_plus"):
        assert np.isclose(getattr(a.reference, name), getattr(b.reference, name), rtol=1e-12)
    da, db = a.derivatives.nondimensional, b.derivatives.nondimensional
    scale = max(abs(v) for v in da.values())
    assert all(abs(da[key] - db[key]) < SIMILARITY_TOLERANCE * scale for key in da)
    la = np.sort_complex(a.modal.eigenvalues)
    lb = np.sort_complex(b.modal.eigenvalues)
    assert np.allclose(la, lb, rtol=0, atol=SIMILARITY_TOLERANCE * np.abs(la).max())
    assert sorted(a.modal.names()) == sorted(b.modal.names())
