"""Model files and derivative tables that are hostile or odd rather than merely wrong: each is one clean
ModelFileError naming the file (and the key where there is one), never a traceback, a hang or raw
terminal control codes."""

from __future__ import annotations

import os
import stat

import pytest

from models import ModelFileError, load_model
from models.loader import MAX_FILE_BYTES
from reports.cli import main

from conftest import FOURIER_KINEMATICS
from stability.tables import load_derivative_table

SYMPETRUM_FOURIER = FOURIER_KINEMATICS


def _error(path) -> ModelFileError:
    with pytest.raises(ModelFileError) as info:
        load_model(path)
    assert str(path) in str(info.value)
    return info.value


def _cli_error(capsys, path) -> str:
    """The CLI's stderr for ``analyze path``: exit 2, no traceback."""
    capsys.readouterr()
    assert main(["analyze", str(path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.startswith("flapstab: error: ")
    return err


# -- numbers TOML accepts but a model cannot hold -----------------------------------------------------

def test_integer_beyond_64_bits(bee_text, write_model, capsys):
    path = write_model(bee_text.replace("mass = 175e-6", "mass = 100000000000000000000000"))
    exc = _error(path)
    assert exc.key == "body.mass" and "64-bit" in str(exc) and "1e23" in str(exc)
    assert len(_cli_error(capsys, path).strip().splitlines()) == 1


def test_integer_of_5000_digits(bee_text, write_model):
    path = write_model(bee_text.replace("mass = 175e-6", "mass = " + "7" * 5000))
    msg = str(_error(path))
    assert "64 bits" in msg and "7777" not in msg  # the number is described, not echoed


def test_huge_integer_in_a_list(bee_text, write_model):
    path = write_model(bee_text.replace("root = [0.0, 0.0, -2.0e-3]", "root = [0.0, 0.0, " + "9" * 400 + "]"))
    exc = _error(path)
    assert exc.key == "wings[0].root[2]" and "400 digits" in str(exc)


# -- bytes that are not UTF-8 TOML ----------------------------------------------------------------------

def test_non_utf8_file_names_line_and_byte(bee_text, tmp_path, capsys):
    path = tmp_path / "latin1.toml"
    path.write_bytes(bee_text.replace("Bumblebee", "Bourdon \xe9t\xe9").encode("latin-1"))
    msg = str(_error(path))
    line = bee_text.splitlines().index('name = "Bumblebee, hovering"') + 1
    assert "UTF-8" in msg and f"line {line}" in msg and "0xe9" in msg
    _cli_error(capsys, path)


def test_byte_order_mark_is_accepted(bee_text, tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + bee_text.encode())
    assert load_model(path).frequency == 155


# -- nesting ------------------------------------------------------------------------------------------

def test_nesting_deeper_than_the_recursion_limit(bee_text, write_model, capsys):
    path = write_model(bee_text + "\nx = " + "[" * 20000 + "]" * 20000 + "\n")
    assert "nested too deeply" in str(_error(path))
    assert len(_cli_error(capsys, path).strip().splitlines()) == 1


def test_nesting_deeper_than_the_format_allows(bee_text, write_model):
    path = write_model(bee_text + "\nx = " + "[" * 40 + "]" * 40 + "\n")
    assert "nested deeper than 32 levels" in str(_error(path))


# -- things that are not regular files ----------------------------------------------------------------

@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_fifo_is_refused_without_blocking(tmp_path, capsys):
    path = tmp_path / "pipe.toml"
    os.mkfifo(path)  # nobody writes: opening it for a blocking read would hang
    assert "FIFO" in str(_error(path))
    assert "FIFO" in _cli_error(capsys, path)


@pytest.mark.skipif(not os.path.exists("/dev/zero") or not stat.S_ISCHR(os.stat("/dev/zero").st_mode),
                    reason="needs /dev/zero")
def test_character_device_is_refused():
    assert "device" in str(_error("/dev/zero"))


def test_directory_is_refused(tmp_path):
    d = tmp_path / "dir.toml"
    d.mkdir()
    assert "directory" in str(_error(d))


def test_oversized_file_names_the_limit(bee_text, write_model):
    path = write_model(bee_text + "\n# " + "x" * MAX_FILE_BYTES + "\n")
    assert str(MAX_FILE_BYTES) in str(_error(path))


# -- text that would reach a terminal raw ---------------------------------------------------------------

@pytest.mark.parametrize("value,code", [("\\u001b[31mred", "U+001B"), ("a\\rb", "U+000D"),
                                        ("evil\\u202egnp", "U+202E"), ("two\\nlines", "U+000A")])
def test_control_characters_in_the_name_are_refused(bee_text, write_model, capsys, value, code):
    path = write_model(bee_text.replace('name = "Bumblebee, hovering"', f'name = "{value}"'))
    exc = _error(path)
    assert exc.key == "name" and code in str(exc)
    err = _cli_error(capsys, path)
    assert "\x1b" not in err and "\u202e" not in err and "\r" not in err


def test_source_may_span_lines(bee_text, write_model):
    path = write_model(bee_text.replace('source = "the starting design example"',
                                        'source = """first line\n\tsecond line"""'))
    assert load_model(path).source == "first line\n\tsecond line"


def test_control_character_in_a_key_name(bee_text, write_model):
    path = write_model(bee_text.replace("[body]", '[body]\n"ma\\u001bss" = 1.0'))
    exc = _error(path)
    assert "U+001B" in str(exc) and "\x1b" not in str(exc)


# -- angles within the documented ranges ----------------------------------------------------------------

def _fourier(bee_text, positional=None, pitch=None, extra=""):
    text = bee_text.split("[wings.kinematics]")[0] + SYMPETRUM_FOURIER + extra
    if positional:
        text = text.replace("positional = { mean = -3.0, harmonics = [[-43.0, 0.0]] }", positional)
    if pitch:
        text = text.replace("pitch = { mean = 98.0, harmonics = [[-77.0, -49.0], [-3.0, 67.0]] }", pitch)
    return text


def test_fourier_text_is_valid(bee_text, write_model):
    assert load_model(write_model(_fourier(bee_text))).wings[0].kinematics.kind == "fourier"


def test_fourier_positional_mean_bounded(bee_text, write_model):
    path = write_model(_fourier(bee_text, positional="positional = { mean = -3000.0, harmonics = [[-43.0, 0.0]] }"))
    exc = _error(path)
    assert exc.key == "wings[0].kinematics.fourier.positional.mean" and "[-90.0, 90.0] [deg]" in str(exc)


def test_fourier_pitch_within_0_180(bee_text, write_model):
    # 150 +- 77 deg reaches 227 deg: beyond the 0-180 deg the format gives the pitch angle
    path = write_model(_fourier(bee_text, pitch="pitch = { mean = 150.0, harmonics = [[-77.0, 0.0]] }"))
    exc = _error(path)
    assert exc.key == "wings[0].kinematics.fourier.pitch" and "[0.0, 180.0] deg" in str(exc)


def test_fourier_harmonic_count_bounded(bee_text, write_model):
    many = ", ".join(["[0.1, 0.0]"] * 10000)
    path = write_model(_fourier(bee_text, pitch=f"pitch = {{ mean = 90.0, harmonics = [{many}] }}"))
    exc = _error(path)
    assert "10000 harmonics" in str(exc) and "64" in str(exc)


def test_phase_bounded(bee_text, write_model):
    text = bee_text.replace("phase = 0.0", "phase = 1e300")
    exc = _error(write_model(text))
    assert exc.key == "wings[0].kinematics.phase" and "[-360.0, 360.0]" in str(exc)


# -- messages ------------------------------------------------------------------------------------------

def test_no_numpy_reprs_in_messages(bee_text, write_model):
    path = write_model(bee_text.replace(
        'airfoil = "dickinson1999"', 'airfoil = { alpha = [0.0, 100.0], cl = [0.0, 1.0], cd = [0.1, 2.0] }'))
    msg = str(_error(path))
    assert "np." not in msg and "float64" not in msg and "[0.0, 100.0]" in msg


def test_long_values_are_shortened(bee_text, write_model):
    path = write_model(bee_text.replace('planform = "ellipse"', 'planform = "' + "e" * 5000 + '"'))
    msg = str(_error(path))
    assert len(msg) < 600 and "5000 characters" in msg


def test_all_problems_reported_at_once_with_suggestions(bee_text, write_model, capsys):
    text = (bee_text.replace("stroke_plane_angle = 6", "stroke_plane_angel = 6")
            .replace("pitch_inertia = 2.3e-9\n", "")
            .replace("mean_stroke_angle = 0", "mean_stroke_angel = 0")
            .replace("length = 13.2e-3", "length = -1.0"))
    exc = _error(write_model(text))
    msg = str(exc)
    assert msg.splitlines()[0].endswith("4 problems (keys 'body.pitch_inertia', 'wings[0].length', "
                                        "'wings[0].kinematics.stroke_plane_angel', "
                                        "'wings[0].kinematics.mean_stroke_angel')")
    assert set(exc.keys) == {"body.pitch_inertia", "wings[0].length", "wings[0].kinematics.stroke_plane_angel",
                             "wings[0].kinematics.mean_stroke_angel"}
    lines = {line.split("':")[0].split("'")[-1]: line for line in msg.splitlines()[1:]}
    assert "did you mean 'wings[0].kinematics.stroke_plane_angle'? (a required key)" in lines[
        "wings[0].kinematics.stroke_plane_angel"]
    # an optional key misspelt would silently take its default: it is named too
    assert "did you mean 'wings[0].kinematics.mean_stroke_angle'?" in lines["wings[0].kinematics.mean_stroke_angel"]
    assert "missing" in lines["body.pitch_inertia"] and "[m]" in lines["wings[0].length"]
    # the misspelt required key is not also reported as missing
    assert "stroke_plane_angle': missing" not in msg
    err = _cli_error(capsys, write_model(text))
    assert len(err.strip().splitlines()) == 5 and "4 problems" in err.splitlines()[0]


def test_unknown_key_far_from_any_known_one(bee_text, write_model):
    exc = _error(write_model(bee_text.replace("[body]", "[body]\nwingspan_of_the_moon = 3")))
    assert "did you mean" not in str(exc) and "not part of flapstab-model/1" in str(exc)


# -- derivative tables ----------------------------------------------------------------------------------

def test_table_errors_name_the_table_format(table_text, tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(table_text.replace("[derivatives]", "[derivatives]\nN_v = 1.0"))
    with pytest.raises(ModelFileError) as info:
        load_derivative_table(p)
    assert "flapstab-derivatives/1" in str(info.value) and "flapstab-model/1" not in str(info.value)


def test_table_reports_all_problems(table_text, tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(table_text.replace("M_q = -0.9", "Mq = -0.9").replace("X_u = -1.2", "X_u = 1e999")
                 .replace("g_plus = 0.1315", "g_plus = " + "1" * 30))
    with pytest.raises(ModelFileError) as info:
        load_derivative_table(p)
    # the 30-digit integer is refused before the table is read: the other problems come after it
    assert info.value.key == "reference.g_plus"
    p.write_text(table_text.replace("M_q = -0.9", "Mq = -0.9").replace("X_u = -1.2", "X_u = inf"))
    with pytest.raises(ModelFileError) as info:
        load_derivative_table(p)
    assert set(info.value.keys) == {"derivatives.Mq", "derivatives.X_u"}
    assert "did you mean 'derivatives.M_q'?" in str(info.value)


def test_table_through_the_cli_with_a_bom_and_control_characters(table_text, tmp_path, capsys):
    p = tmp_path / "t.toml"
    p.write_bytes(b"\xef\xbb\xbf" + table_text.encode())
    capsys.readouterr()
    assert main(["analyze", str(p)]) == 0
    p.write_text(table_text.replace('name = "test table"', 'name = "\\u001b]0;title\\u0007"'))
    err = _cli_error(capsys, p)
    assert "\x1b" not in err and "\x07" not in err and "key 'name'" in err


def test_one_sided_bounds_are_not_written_as_intervals_to_inf(bee_text, write_model):
    msg = str(_error(write_model(bee_text.replace("mass = 175e-6", "mass = -1.0"))))
    assert "expected a value > 0.0 [kg]" in msg and "inf" not in msg


def test_no_numpy_reprs_from_a_moved_control(bee):
    """Trim moves controls by numpy floats; a control moved out of range says so plainly."""
    import numpy as np

    with pytest.raises(ModelFileError) as info:
        bee.with_control("frequency", np.float64(-1000.0))
    assert "got -845.0" in str(info.value) and "np." not in str(info.value)


def test_table_lengths_bounded(bee_text, write_model):
    n = 5000
    alpha = ", ".join(str(90.0 * i / (n - 1)) for i in range(n))
    ones = ", ".join(["1.0"] * n)
    exc = _error(write_model(bee_text.replace(
        'airfoil = "dickinson1999"', f"airfoil = {{ alpha = [{alpha}], cl = [{ones}], cd = [{ones}] }}")))
    assert exc.key == "wings[0].airfoil.alpha" and "5000 values; at most 1000" in str(exc)
