"""The book's results tables (neuralcontrol.book.Table): HTML for the page, the same cells as text."""

import math
import re

import pandas as pd
import pytest

from neuralcontrol.book import Table
from neuralcontrol.book.tables import MISSING


def frame():
    return pd.DataFrame({"J": [1.234567, math.nan], "runs": [3, 4], "name": ["<a>", "b"]},
                        index=pd.Index(["lr_small", "lr_large"], name="set-up"))


def cells(html: str) -> list[str]:
    """The text of every <td> in ``html``, in order."""
    return [part.split("</td>")[0] for part in html.split("<td>")[1:]]


def test_formats_missing_values_and_note_in_html_and_text():
    table = Table(frame(), formats={"J": ".3f"}, note="— : the second set-up has no J", caption="Two set-ups.")
    html = table._repr_html_()
    assert cells(html) == ["1.235", "3", "&lt;a&gt;", MISSING, "4", "b"]  # escaped, formatted, a dash for NaN
    assert html.startswith('<p class="results-caption">Two set-ups.</p>')
    assert html.endswith('<p class="results-note">— : the second set-up has no J</p>')
    text = table.text().splitlines()
    assert text[0] == "Two set-ups." and text[-1] == "— : the second set-up has no J"
    assert "1.235" in text[3] and MISSING in text[4] and not re.search(r"\bnan\b", table.text(), re.I)


def test_one_format_for_every_number_and_a_series():
    table = Table(pd.Series({"training": 61.6323, "intervals": 0.0346}, name="seconds"), formats=".1f")
    assert cells(table._repr_html_()) == ["61.6", "0.0"]
    assert "seconds" in table.text().splitlines()[0]  # the unit is the column's header


def test_code_index_shows_the_labels_as_code_and_still_escapes_the_cells():
    html = Table(frame(), formats={"J": ".2f"}, note="— : none", code_index=True)._repr_html_()
    assert "<th><code>lr_small</code></th>" in html and "<th><code>lr_large</code></th>" in html
    assert cells(html) == ["1.23", "3", "&lt;a&gt;", MISSING, "4", "b"]


def test_code_columns_and_the_setup_table_show_python_as_code():
    html = Table(frame(), note="— : none", code_columns=["name"])._repr_html_()
    assert cells(html)[2] == "<code>&lt;a&gt;</code>" and cells(html)[0] == "1.234567"
    from neuralcontrol.book import setup_table
    from neuralcontrol.book.sections.kuramoto import Setup

    table = setup_table(Setup())
    html = table._repr_html_()
    assert "<th>parameter</th>" in html  # the index keeps its name
    assert "<th><code>instance.convention</code></th>" in html and "<td><code>reference_code</code></td>" in html
    assert table["value"]["instance.convention"] == "reference_code"  # still a frame to index


def test_missing_values_need_a_note():
    with pytest.raises(ValueError, match="note"):
        Table(frame())


@pytest.mark.parametrize("bad, match", [
    (dict(formats={"energy": ".2f"}), "formats: no column"),
    (dict(code_columns=["energy"]), "code_columns: no column"),
])
def test_bad_arguments_are_refused(bad, match):
    with pytest.raises(ValueError, match=match):
        Table(frame(), note="n", **bad)


def test_frame_must_be_a_table():
    with pytest.raises(ValueError, match="frame must be"):
        Table([[1, 2]])

