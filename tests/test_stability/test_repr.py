"""Readable text and HTML forms of the results (what a notebook shows): units, conventions, escaping."""

from __future__ import annotations

import re

from derivatives.estimator import NAMES, Derivatives


def test_derivatives_repr_lists_every_derivative_with_its_unit():
    d = Derivatives(dict.fromkeys(NAMES, 0.5), {k: 1e-3 for k in NAMES}, dict.fromkeys(NAMES, 1e-4), 0.01)
    text = repr(d)
    for k in NAMES:
        assert re.search(rf"^  {k} ", text, re.M)
    # SI units of dX/du, dX/dq, dM/du, dM/dq (force per m/s, per rad/s; moment the same times m)
    assert "N s/m" in text and "N m s" in text and "Derivatives(" not in text
    html = d._repr_html_()
    assert html.count("<tr>") == 1 + len(NAMES)


def test_stability_result_repr_and_html(write_model, table_text):
    from stability import analyze

    r = analyze(write_model(table_text.replace('name = "test table"', 'name = "<b>table</b> & co"'), "t.toml"))
    text = repr(r)
    assert "per wingbeat" in text and "(u+, w+, q+, theta)" in text and "derivative table" in text
    assert "StabilityResult(model=" not in text  # not the dataclass dump
    html = r._repr_html_()
    assert "<b>table</b>" not in html and "&lt;b&gt;table&lt;/b&gt; &amp; co" in html


def test_derivative_table_repr_names_its_reference_and_escapes_html():
    import tomllib

    from conftest import DERIVATIVE_TABLE
    from stability.tables import table_from_dict

    table = table_from_dict(tomllib.loads(DERIVATIVE_TABLE.replace('name = "test table"', 'name = "a <b> table"')))
    text = repr(table)
    # the table's own m+ (10.98 in the test table) and its derivatives are shown, not a dataclass dump
    assert "m+ 10.98" in text and "M_u" in text and "PlusReference(" not in text
    page = table._repr_html_()
    assert "a &lt;b&gt; table" in page and "<b> table" not in page
