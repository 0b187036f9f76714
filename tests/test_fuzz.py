"""Fuzz the command line with mutated model files, derivative tables and ingest directories.

Whatever the file holds, ``flapstab`` exits 0 (a result), 2 (bad input) or 3 (the analysis failed);
no exception escapes ``reports.cli.main`` and no non-finite number is printed. The mutations start from
valid files: keys dropped or misspelt, values replaced by extreme or odd TOML/JSON values, bytes
corrupted.

The fast suite runs a few derandomized examples of each (a few seconds in all); ``-m slow`` runs many
more with random seeds, and ``FLAPSTAB_FUZZ_EXAMPLES=N`` sets that number.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import math
import os
import re
import shutil
import tempfile
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from reports.cli import main

from conftest import BEE, DERIVATIVE_TABLE, FOURIER_KINEMATICS

FOURIER_BEE = (BEE.split("[wings.kinematics]")[0] + FOURIER_KINEMATICS
               + "deviation = { mean = 0.0, cos = [0.0, 5.0] }\n")

# Odd but syntactically valid values, including the extremes of the physical scales (frequency =
# 1e300, length = 1e-300, the smallest subnormal, the largest double): the trim's scale and force-level
# checks and the modal analysis's round-off bounds must turn them into clean errors too. The string,
# type, control-character, integer-range and structure mutations reach every key.
ODD_VALUES = [
    0, -1, 1, 2**63 - 1, -(2**63), 10**23, int("9" * 30), 0.0, -0.0, 0.5, 90.0, 180.0, -3000.0, 1e6, -1e6,
    1e300, 1e-300, 5e-324, 1.7976931348623157e308,
    float("nan"), float("inf"), float("-inf"), True, "", "ellipse", "\x1b[31mred", "a\u202eb", "x" * 300,
    [], [0.0], [1.0, 2.0, 3.0], [[1.0, 2.0]], [[[[[]]]]], {}, {"mean": 0.0}, {"r": [0.0, 1.0], "chord": [1.0, 1.0]},
]
EXTREMES = [float(x) for x in os.environ.get("FLAPSTAB_FUZZ_EXTREMES", "").split(",") if x]
NUMBERS = [0.9, 1.1, 1.5, 0.5, 2.0, -1.0]  # factors applied to a numeric value (stay within a decade)


def _toml_value(v) -> str:
    """One value in TOML (inline tables and arrays; strings with JSON escapes, which TOML shares)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(doc: dict) -> str:
    return "".join(f"{json.dumps(str(k))} = {_toml_value(v)}\n" for k, v in doc.items())


def _paths(doc, prefix=()):
    """Every (path, value) of a nested dict/list document."""
    out = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for k, v in items:
        out.append((prefix + (k,), v))
        out.extend(_paths(v, prefix + (k,)))
    return out


def _parent(doc, path):
    for k in path[:-1]:
        doc = doc[k]
    return doc


def _misspell(key: str, draw) -> str:
    if not key:
        return "x"
    i = draw(st.integers(0, len(key) - 1))
    op = draw(st.sampled_from(["drop", "double", "swap", "replace"]))
    if op == "drop":
        return key[:i] + key[i + 1:] or "x"
    if op == "double":
        return key[:i] + key[i] + key[i:]
    if op == "swap" and i + 1 < len(key):
        return key[:i] + key[i + 1] + key[i] + key[i + 2:]
    return key[:i] + "q" + key[i + 1:]


@st.composite
def mutated_document(draw, doc: dict):
    """``doc`` after one to three mutations: a key dropped or misspelt, a value replaced."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        if not paths:
            break
        path, value = draw(st.sampled_from(paths))
        parent = _parent(doc, path)
        op = draw(st.sampled_from(["drop", "misspell", "odd", "scale"]))
        if op == "drop":
            if isinstance(parent, dict):
                del parent[path[-1]]
            elif isinstance(parent, list):
                parent.pop(path[-1])
        elif op == "misspell" and isinstance(parent, dict):
            parent[_misspell(str(path[-1]), draw)] = parent.pop(path[-1])
        elif op == "scale" and isinstance(value, (int, float)) and not isinstance(value, bool):
            parent[path[-1]] = value * draw(st.sampled_from(NUMBERS))
        else:
            # a copy: a later mutation must not change the shared list of odd values
            parent[path[-1]] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES + EXTREMES)))
    return doc


@st.composite
def corrupted_bytes(draw, data: bytes):
    """``data`` with a few bytes replaced, inserted or deleted."""
    b = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, max(len(b) - 1, 0)))
        op = draw(st.sampled_from(["replace", "insert", "delete"]))
        byte = draw(st.sampled_from([0x00, 0x1B, 0x22, 0x5B, 0x5D, 0x3D, 0x0A, 0xFF, 0xC3, 0xEF, 0x31, 0x2E]))
        if op == "replace" and b:
            b[i] = byte
        elif op == "insert":
            b.insert(i, byte)
        elif b:
            del b[i]
    return bytes(b)


def model_file_contents():
    docs = [tomllib.loads(BEE), tomllib.loads(FOURIER_BEE)]
    as_doc = st.sampled_from(docs).flatmap(mutated_document).map(lambda d: to_toml(d).encode())
    as_bytes = st.sampled_from([BEE.encode(), FOURIER_BEE.encode()]).flatmap(corrupted_bytes)
    return st.one_of(as_doc, as_bytes)


def table_contents():
    doc = tomllib.loads(DERIVATIVE_TABLE)
    return st.one_of(mutated_document(doc).map(lambda d: to_toml(d).encode()),
                     corrupted_bytes(DERIVATIVE_TABLE.encode()))


# a non-finite number in the text report; a note may quote a bad input value ("got nan", "(value inf)")
_NONFINITE_TEXT = re.compile(r"(?<![A-Za-z_])(?<!got )(?<!got -)(?<!value )(?<!value -)[-+]?(nan|inf|infinity)"
                             r"(?![A-Za-z_])", re.IGNORECASE)


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``main(argv)`` in process: the status, stdout and stderr; an escaping exception fails the test."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(argv)
        except SystemExit as exc:  # argparse
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def check_outcome(argv, rc, out, err, *, json_out: bool):
    where = f"flapstab {' '.join(argv)}: exit {rc}\nstderr: {err[-2000:]}"
    assert rc in (0, 2, 3), where
    assert "Traceback" not in err, where
    if rc == 2:
        assert err.startswith("flapstab: error: "), where
    if json_out and rc == 0:
        def refuse(name):
            raise AssertionError(f"non-finite number {name} in the JSON document; {where}")

        json.loads(out, parse_constant=refuse)
    else:
        # notes may quote the bad input that caused them (a model file's value, say): not a result
        out = "\n".join(line for line in out.splitlines() if not line.lstrip().startswith("note:"))
        m = _NONFINITE_TEXT.search(out)
        assert m is None, f"non-finite number {m.group(0)!r} in the output; {where}\n{out[max(0, m.start() - 300):m.end() + 100]}"


def _fuzz_file(content: bytes, command: str, json_out: bool):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.toml"
        path.write_bytes(content)
        argv = [command, str(path)] + (["--json"] if json_out else [])
        rc, out, err = run_cli(argv)
    check_outcome(argv, rc, out, err, json_out=json_out)


FAST = settings(max_examples=int(os.environ.get("FLAPSTAB_FUZZ_FAST", "12")), deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
LONG = settings(max_examples=int(os.environ.get("FLAPSTAB_FUZZ_EXAMPLES", "400")), deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@FAST
@given(content=model_file_contents(), command=st.sampled_from(["trim", "analyze"]), json_out=st.booleans())
def test_fuzz_model_files(content, command, json_out):
    _fuzz_file(content, command, json_out)


@FAST
@given(content=table_contents(), json_out=st.booleans())
def test_fuzz_derivative_tables(content, json_out):
    _fuzz_file(content, "analyze", json_out)


# -- ingest directories -----------------------------------------------------------------------------------

_CASES_DIR = None


def _cases_dir() -> Path:
    """One valid cases directory (bee, quasi-steady results), made once per session."""
    global _CASES_DIR
    if _CASES_DIR is None:
        d = Path(tempfile.mkdtemp(prefix="flapstab-fuzz-")) / "runs"
        model = d.parent / "bee.toml"
        model.write_text(BEE)
        rc, _, err = run_cli(["cases", str(model), "--out", str(d), "--fill-with", "quasi-steady", "--cycles", "2"])
        assert rc == 0, err
        _CASES_DIR = d
    return _CASES_DIR


@st.composite
def ingest_mutation(draw):
    """(file name, new bytes) for one file of the cases directory."""
    d = _cases_dir()
    name = draw(st.sampled_from(["cases.json", "cases.json", "base.csv", "u_plus.csv", "model.toml"]))
    if not (d / name).exists():
        name = "cases.json"
    data = (d / name).read_bytes()
    if name == "cases.json" and draw(st.booleans()):
        doc = draw(mutated_document(json.loads(data)))
        return name, json.dumps(doc).encode()
    if name == "model.toml" and draw(st.booleans()):
        return name, to_toml(draw(mutated_document(tomllib.loads(data.decode())))).encode()
    return name, draw(corrupted_bytes(data))


@FAST
@given(mutation=ingest_mutation(), json_out=st.booleans())
def test_fuzz_ingest_directories(mutation, json_out):
    name, content = mutation
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "runs"
        shutil.copytree(_cases_dir(), d)
        (d / name).write_bytes(content)
        argv = ["ingest", str(d)] + (["--json"] if json_out else [])
        rc, out, err = run_cli(argv)
    check_outcome(argv, rc, out, err, json_out=json_out)


# -- the long run ----------------------------------------------------------------------------------------

@pytest.mark.slow
@LONG
@given(content=model_file_contents(), command=st.sampled_from(["trim", "analyze"]), json_out=st.booleans())
def test_fuzz_model_files_long(content, command, json_out):
    _fuzz_file(content, command, json_out)


@pytest.mark.slow
@LONG
@given(content=table_contents(), json_out=st.booleans())
def test_fuzz_derivative_tables_long(content, json_out):
    _fuzz_file(content, "analyze", json_out)


@pytest.mark.slow
@LONG
@given(mutation=ingest_mutation(), json_out=st.booleans())
def test_fuzz_ingest_directories_long(mutation, json_out):
    test_fuzz_ingest_directories.hypothesis.inner_test(mutation, json_out)
