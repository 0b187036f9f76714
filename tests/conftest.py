"""Shared fixtures: a small valid model file and helpers to write variants of it."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

# The bumblebee example of flapstab's starting design (numbers after Sun & Xiong 2005 as the design doc gives
# them); used as a one-pair flyer for loader and backend tests.
BEE = textwrap.dedent(
    """
    format = "flapstab-model/1"
    name = "Bumblebee, hovering"
    source = "the starting design example"

    [environment]
    air_density = 1.225
    gravity = 9.81

    [body]
    mass = 175e-6
    pitch_inertia = 2.3e-9
    body_angle = 57.5

    [[wings]]
    name = "wings"
    length = 13.2e-3
    mean_chord = 4.01e-3
    planform = "ellipse"
    r2 = 0.55
    root = [0.0, 0.0, -2.0e-3]
    airfoil = "dickinson1999"

    [wings.kinematics]
    frequency = 155
    stroke_plane_angle = 6
    stroke_amplitude = 116
    mean_stroke_angle = 0
    aoa_downstroke = 30
    aoa_upstroke = 30
    rotation_duration = 0.2
    rotation_timing = 0.0
    phase = 0.0
    """
)


# Fourier kinematics in place of the bee's parametric ones (Sympetrum-like series of 000's fit form;
# values chosen for the tests): append to ``BEE.split("[wings.kinematics]")[0]``.
FOURIER_KINEMATICS = """
[wings.kinematics]
frequency = 155
stroke_plane_angle = 6
[wings.kinematics.fourier]
positional = { mean = -3.0, harmonics = [[-43.0, 0.0]] }
pitch = { mean = 98.0, harmonics = [[-77.0, -49.0], [-3.0, 67.0]] }
"""

# A derivative table with values chosen for the tests (not a published case): used by the table and
# report tests, which check its eigenvalues against a matrix built by hand.
DERIVATIVE_TABLE = textwrap.dedent(
    """
    format = "flapstab-derivatives/1"
    name = "test table"
    source = "values chosen for the test"
    [reference]
    m_plus = 10.98
    Iy_plus = 4.18
    g_plus = 0.1315
    wingbeat_frequency = 36.0
    [derivatives]
    X_u = -1.2
    X_w = 0.05
    X_q = -0.1
    Z_u = -0.03
    Z_w = -1.1
    Z_q = 0.02
    M_u = 1.9
    M_w = -0.2
    M_q = -0.9
    """
)


@pytest.fixture
def table_text() -> str:
    return DERIVATIVE_TABLE


@pytest.fixture
def bee_text() -> str:
    return BEE


@pytest.fixture
def write_model(tmp_path):
    """Write model text to a file and return its path."""

    def _write(text: str, name: str = "model.toml") -> Path:
        p = tmp_path / name
        p.write_text(text, encoding="utf-8")
        return p

    return _write


@pytest.fixture
def bee(write_model):
    from models import load_model

    return load_model(write_model(BEE))
