"""Command line: documents, exit statuses and atomic output."""

from __future__ import annotations

import json
import subprocess
import sys

from reports.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "reports.cli", *args], capture_output=True, text=True)


def test_analyze_json_document(bee_text, write_model):
    path = write_model(bee_text)
    proc = run("analyze", str(path), "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    for key in ("format", "model", "backend", "reference", "trim", "derivatives", "system_matrix", "modes", "cost"):
        assert key in doc
    assert doc["format"] == "flapstab-analysis/1"
    assert set(doc["derivatives"]["nondimensional"]) == {f"{r}_{c}" for r in "XZM" for c in "uwq"}
    assert doc["trim"]["converged"] is True
    assert doc["system_matrix"][3] == [0.0, 0.0, 1.0, 0.0]
    for m in doc["modes"]:
        assert ("time_to_double_s" in m) != ("time_to_half_s" in m)
        assert ("period_s" in m) == (len(m["eigenvalues"]) == 2)
    for part in ("trim", "derivatives", "modes"):
        assert doc["cost"][part]["wall_s"] >= 0


def test_trim_json(bee_text, write_model):
    proc = run("trim", str(write_model(bee_text)), "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["converged"] and set(doc["controls"]) == {"mean_stroke_angle", "aoa_mean", "aoa_difference"}
    assert set(doc["control_effectiveness"]["aoa_mean"]) >= {"X", "Z", "M"}


def test_text_report_has_conventions_and_modes(bee_text, write_model, capsys):
    assert main(["analyze", str(write_model(bee_text))]) == 0
    out = capsys.readouterr().out
    for words in ("stability axes", "U_ref", "step study", "System matrix", "unstable oscillatory", "wingbeats"):
        assert words in out


def test_output_written_atomically_and_not_on_failure(bee_text, write_model, tmp_path):
    out = tmp_path / "report.json"
    assert main(["analyze", str(write_model(bee_text)), "--json", "--output", str(out)]) == 0
    assert json.loads(out.read_text())["format"] == "flapstab-analysis/1"
    assert not list(tmp_path.glob(".report.json.*"))  # no temporary left behind
    # a flyer too heavy for its wings cannot trim: exit 3, the old file untouched
    old = out.read_text()
    heavy = write_model(bee_text.replace("mass = 175e-6", "mass = 1.0"), "heavy.toml")
    assert main(["analyze", str(heavy), "--json", "--output", str(out)]) == 3
    assert out.read_text() == old


def test_failure_exit_3_one_message(bee_text, write_model):
    # five times the mass: a plausible force level the controls cannot reach
    heavy = write_model(bee_text.replace("mass = 175e-6", "mass = 875e-6"), "heavy.toml")
    proc = run("trim", str(heavy))
    assert proc.returncode == 3
    assert "did not converge" in proc.stderr and "Traceback" not in proc.stderr
    assert "deg" in proc.stderr  # controls in the report's units, not bare radians


def test_unit_slip_is_named(bee_text, write_model):
    # mass in mg instead of kg: the force coefficient hover would need is caught before any iteration
    slip = write_model(bee_text.replace("mass = 175e-6", "mass = 175.0"), "slip.toml")
    proc = run("trim", str(slip))
    assert proc.returncode == 3
    assert "force coefficient" in proc.stderr and "body.mass [kg]" in proc.stderr


def test_trim_failure_json_document(bee_text, write_model, capsys):
    heavy = write_model(bee_text.replace("mass = 175e-6", "mass = 875e-6"), "heavy.toml")
    assert main(["trim", str(heavy), "--json"]) == 3
    doc = json.loads(capsys.readouterr().out)
    assert doc["format"] == "flapstab-trim-failure/1" and doc["converged"] is False
    assert set(doc["controls"]) == {"mean_stroke_angle", "aoa_mean", "aoa_difference"} and doc["reason"]
    assert abs(doc["residual"]["Z"]) > 0


def test_unknown_backend_exit_2(bee_text, write_model):
    proc = run("analyze", str(write_model(bee_text)), "--backend", "nope")
    assert proc.returncode == 2 and "unknown backend" in proc.stderr


def test_models_lists_builtins():
    proc = run("models")
    assert proc.returncode == 0


def test_backend_option_reaches_the_backend(bee_text, write_model, capsys):
    path = str(write_model(bee_text))
    assert main(["analyze", path, "--json", "--backend-option", "inflow=uniform", "--backend-option", "n_time=64"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["backend_options"]["inflow"] == "uniform" and doc["backend_options"]["n_time"] == 64
    assert main(["analyze", path, "--backend-option", "inflow=uniform"]) == 0
    assert "inflow = uniform" in capsys.readouterr().out  # the text report names the options it ran with


def test_bad_backend_option_exit_2_naming_it(bee_text, write_model, capsys):
    path = str(write_model(bee_text))
    assert main(["analyze", path, "--backend-option", "inflw=uniform"]) == 2
    assert "inflw" in capsys.readouterr().err
    assert main(["trim", path, "--backend-option", "inflow=sideways"]) == 2
    assert "inflow must be 'uniform' or 'skewed'" in capsys.readouterr().err
    # values are checked against the type of the constructor's default, so a Python spelling of a
    # switch or a fractional count is refused instead of being taken as a truthy string or truncated
    for option, words in (("translational=False", "true or false"), ("n_time=9.7", "an integer"),
                          ("n_time=abc", "an integer")):
        assert main(["trim", path, "--backend-option", option]) == 2
        assert words in capsys.readouterr().err
