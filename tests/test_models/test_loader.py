"""Model files: loading, and every kind of bad input rejected with file, key, value and unit."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from models import ModelFileError, load_model
from models.flyer import Flyer


def test_loads_example(bee):
    assert isinstance(bee, Flyer)
    assert bee.frequency == 155
    w = bee.wings[0]
    assert math.isclose(w.kinematics.stroke_amplitude, math.radians(116))
    assert math.isclose(w.kinematics.stroke_plane_angle, math.radians(6))
    assert w.root == (0.0, 0.0, -2.0e-3)
    assert math.isclose(bee.total_wing_area, 2 * 13.2e-3 * 4.01e-3)


def test_frozen(bee):
    with pytest.raises(Exception):
        bee.frequency = 1.0


CASES = [
    # (old text, new text, key named in the message, words expected in the message)
    ("mass = 175e-6", "mass = 175e-6\nmas = 1.0", "body.mas", "unknown key"),
    ("stroke_amplitude = 116", "stroke_amplitud = 116", "stroke_amplitude", "required"),
    ("mass = 175e-6", 'mass = "heavy"', "body.mass", "kg"),
    ("mass = 175e-6", "mass = -1.0", "body.mass", "kg"),
    ("mass = 175e-6", "mass = nan", "body.mass", "finite"),
    ("pitch_inertia = 2.3e-9", "pitch_inertia = 0.0", "body.pitch_inertia", "kg m^2"),
    ("length = 13.2e-3", "length = -13.2e-3", "wings[0].length", "[m]"),
    ("mean_chord = 4.01e-3", "mean_chord = inf", "wings[0].mean_chord", "finite"),
    ("frequency = 155", "frequency = 0", "wings[0].kinematics.frequency", "Hz"),
    ("aoa_downstroke = 30", "aoa_downstroke = 95", "wings[0].kinematics.aoa_downstroke", "deg"),
    ("aoa_upstroke = 30", "aoa_upstroke = -1", "wings[0].kinematics.aoa_upstroke", "deg"),
    ("stroke_amplitude = 116", "stroke_amplitude = 0", "wings[0].kinematics.stroke_amplitude", "(0.0, 180.0]"),
    ("stroke_amplitude = 116", "stroke_amplitude = 181", "wings[0].kinematics.stroke_amplitude", "deg"),
    ("r2 = 0.55", "r2 = 0.60", "wings[0].r2", "0.5590"),
    ('planform = "ellipse"', 'planform = "circle"', "wings[0].planform", "ellipse"),
    ('airfoil = "dickinson1999"', 'airfoil = "naca0012"', "wings[0].airfoil", "dickinson1999"),
    ('airfoil = "dickinson1999"', 'airfoil = { alpha = [-100.0, 0.0, 90.0], cl = [0.0, 0.0, 0.0], cd = [2.0, 0.1, 2.0] }',
     "wings[0].airfoil.alpha", "[-90, 90] deg"),
    ("root = [0.0, 0.0, -2.0e-3]", "root = [0.0, 0.0]", "wings[0].root", "[m]"),
    ('format = "flapstab-model/1"', 'format = "flapstab-model/2"', "format", "flapstab-model/1"),
    ("phase = 0.0", "phase = 0.0\n[trim]\ncontrols = ['mean_stroke_angle', 'aoa_man', 'aoa_difference']",
     "trim.controls", "aoa_man"),
    ("phase = 0.0", "phase = 0.0\n[trim]\ncontrols = ['mean_stroke_angle', 'aoa_mean']", "trim.controls", "exactly three"),
    # a misspelt required key: the message lists what the table does have
    ("root = [0.0, 0.0, -2.0e-3]", "hinge = [0.0, 0.0, -2.0e-3]", "wings[0].root", "hinge"),
]


@pytest.mark.parametrize("old,new,key,words", CASES)
def test_bad_input_names_file_key_and_expectation(bee_text, write_model, old, new, key, words):
    assert old in bee_text
    path = write_model(bee_text.replace(old, new, 1))
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    msg = str(info.value)
    assert str(path) in msg
    assert key in msg
    assert words in msg
    assert isinstance(info.value, ValueError)


def test_toml_syntax_error_has_line(bee_text, write_model):
    text = bee_text.replace("mass = 175e-6", "mass = = 175e-6")
    line = text.splitlines().index("mass = = 175e-6") + 1
    with pytest.raises(ModelFileError) as info:
        load_model(write_model(text))
    assert f"line {line}" in str(info.value)


def test_fourier_and_parametric_exclusive(bee_text, write_model):
    text = bee_text + "\n[wings.kinematics.fourier]\npositional = { mean = 0.0, cos = [-50.0] }\npitch = { mean = 90.0 }\n"
    with pytest.raises(ModelFileError, match="not allowed together"):
        load_model(write_model(text))


def test_fourier_forms_agree(write_model, bee_text):
    """cos/sin and amplitude/phase forms give the same series (A cos(x + p) = A cos p cos x - A sin p sin x)."""
    import numpy as np

    base = bee_text.split("[wings.kinematics]")[0]
    head = "[wings.kinematics]\nfrequency = 155\nstroke_plane_angle = 6\n[wings.kinematics.fourier]\n"
    a = load_model(write_model(base + head + "positional = { mean = 1.0, harmonics = [[-50.0, 30.0]] }\n"
                               "pitch = { mean = 90.0, harmonics = [[-45.0, 120.0]] }\n", "a.toml"))
    c30, s30 = math.cos(math.radians(30)), math.sin(math.radians(30))
    c120, s120 = math.cos(math.radians(120)), math.sin(math.radians(120))
    b = load_model(write_model(base + head + f"positional = {{ mean = 1.0, cos = [{-50 * c30}], sin = [{50 * s30}] }}\n"
                               f"pitch = {{ mean = 90.0, cos = [{-45 * c120}], sin = [{45 * s120}] }}\n", "b.toml"))
    tau = np.linspace(0, 1, 17)
    for fn in ("positional", "pitch"):
        va, ra = getattr(a.wings[0].kinematics, fn)(tau)
        vb, rb = getattr(b.wings[0].kinematics, fn)(tau)
        assert np.allclose(va, vb, atol=1e-12) and np.allclose(ra, rb, atol=1e-12)
    # and the value itself: at tau = 0, phi = mean + A cos(p)
    assert math.isclose(a.wings[0].kinematics.positional(np.array([0.0]))[0][0], math.radians(1.0 - 50 * c30))


def test_cli_bad_file_exit_2_one_line(bee_text, write_model):
    path = write_model(bee_text.replace("mass = 175e-6", "mass = -3"))
    for cmd in ("trim", "analyze"):
        proc = subprocess.run([sys.executable, "-m", "reports.cli", cmd, str(path)], capture_output=True, text=True)
        assert proc.returncode == 2
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and "body.mass" in lines[0] and "Traceback" not in proc.stderr


def test_trapezoidal_sweep_matches_003(bee_text, write_model):
    """003, section 2: 70 deg at 0.2 Hz with a 0.12-period decel/acceleration gives 30.68 deg/s in the
    translational phase (an independent number: 003 quotes it from its robot's encoder set-up)."""
    import numpy as np

    text = bee_text.replace("frequency = 155", "frequency = 0.2").replace("stroke_amplitude = 116", (
        'stroke_amplitude = 70\npositional_waveform = "trapezoidal"\nacceleration_duration = 0.12'))
    k = load_model(write_model(text)).wings[0].kinematics
    tau = np.linspace(0.0, 1.0, 4001)
    phi, rate = k.positional(tau)
    assert math.isclose(math.degrees(rate.max()) * 0.2, 30.68, rel_tol=2e-4)  # 003 prints 4 digits
    assert math.isclose(math.degrees(np.ptp(phi)), 70.0, rel_tol=1e-9)
    # central differences of step 1/4000 near the rate kinks err by ~ pi dtau/(2 d) ~ 3e-3 of the peak
    assert np.allclose(np.gradient(phi, tau)[1:-1], rate[1:-1], atol=5e-3 * rate.max())
