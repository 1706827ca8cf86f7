"""``Table``: a results table as a page shows it, an HTML table in the book and aligned text in a terminal (and for
nbval, which compares the text), with each column's number format, a unit in its header, and a dash with a note
where a value does not exist."""

from __future__ import annotations

import html
import numbers
from typing import Callable, Mapping, Optional, Sequence, Union

import pandas as pd

__all__ = ["Table", "MISSING"]

#: What a cell shows where its value does not exist (pandas' NaN); the table's ``note`` says why.
MISSING = "—"

Format = Union[str, Callable[[object], str]]


class Table:
    """``frame`` shown as a table: ``formats`` gives one format spec (``".4g"``) for every number or one per column
    (``{"seconds": ".1f"}``), ``missing`` stands where a value does not exist (``nan``), and ``note`` (required
    when there is one) says why it is missing or what the numbers mean; ``caption`` heads the table.
    ``code_index``: the row labels are code (parameter names, argument values) and are shown as code;
    ``code_columns``: the columns whose cells are."""

    def __init__(self, frame: Union[pd.DataFrame, pd.Series], *,
                 formats: Union[Format, Mapping[str, Format], None] = None, note: Optional[str] = None,
                 caption: Optional[str] = None, missing: str = MISSING, code_index: bool = False,
                 code_columns: Sequence[str] = ()):
        if isinstance(frame, pd.Series):
            frame = frame.to_frame()
        if not isinstance(frame, pd.DataFrame):
            raise ValueError(f"frame must be a pandas DataFrame or Series, got {type(frame).__name__}")
        if isinstance(formats, Mapping):
            unknown = sorted(set(formats) - set(frame.columns))
            if unknown:
                raise ValueError(f"formats: no column {unknown} in the table (it has {list(frame.columns)})")
        unknown = sorted(set(code_columns) - set(frame.columns))
        if unknown:
            raise ValueError(f"code_columns: no column {unknown} in the table (it has {list(frame.columns)})")
        if frame.isna().to_numpy().any() and not note:
            raise ValueError("note: the table has missing values; say why they are missing")
        self.frame, self.formats, self.note, self.caption, self.missing = frame, formats, note, caption, missing
        self.code_index, self.code_columns = code_index, tuple(code_columns)

    def _formatters(self) -> Optional[dict]:
        """One formatter per column with a format; the others keep pandas' own (NaN is pandas' ``na_rep``)."""
        if self.formats is None:
            return None
        specs = self.formats if isinstance(self.formats, Mapping) else dict.fromkeys(self.frame.columns, self.formats)

        def formatter(spec: Format) -> Callable[[object], str]:
            def show(value) -> str:
                if callable(spec):
                    return spec(value)
                return format(value, spec) if isinstance(value, numbers.Number) and not isinstance(value, bool) \
                    else str(value)
            return show

        return {column: formatter(spec) for column, spec in specs.items()}

    def text(self) -> str:
        """The table as aligned text, with its caption and note."""
        body = self.frame.to_string(formatters=self._formatters(), na_rep=self.missing)
        return "\n".join(part for part in (self.caption, body, self.note) if part)

    def __repr__(self) -> str:
        return self.text()

    @staticmethod
    def _html_cell(show: Optional[Callable[[object], str]], code: bool) -> Callable[[object], str]:
        """A cell's HTML, escaped (``to_html`` then escapes nothing): its formatted text, as code where asked."""
        wrap = "<code>{}</code>" if code else "{}"
        return lambda value: wrap.format(html.escape(show(value) if show else str(value)))

    def _repr_html_(self) -> str:
        frame, formatters, escape = self.frame, self._formatters(), True
        if self.code_index or self.code_columns:  # code as <code>: the cells are escaped here, to_html then does not
            frame = frame.copy()
            if self.code_index:
                frame.index = pd.Index([f"<code>{html.escape(str(label))}</code>" for label in frame.index],
                                       name=frame.index.name)
            formatters = dict(formatters or {})
            for column in frame.columns:
                show, code = formatters.get(column), column in self.code_columns
                if show is not None or code or not pd.api.types.is_numeric_dtype(frame[column]):
                    formatters[column] = self._html_cell(show, code)
            escape = False
        table = frame.to_html(formatters=formatters, na_rep=self.missing, border=0, classes="results-table",
                              escape=escape)
        caption = f"<p class=\"results-caption\">{html.escape(self.caption)}</p>\n" if self.caption else ""
        note = f"\n<p class=\"results-note\">{html.escape(self.note)}</p>" if self.note else ""
        return f"{caption}{table}{note}"
