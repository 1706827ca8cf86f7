"""Small fixes to the HTML that Jupyter Book 1.x (Sphinx 7.4) writes, found by the browser check.

- Sphinx 7.x emits an inline script added with ``add_js_file(None, body=...)`` once per registration, and
  sphinx-thebe and sphinx-togglebutton register theirs again for every page (fixed upstream in Sphinx 8,
  sphinx-doc/sphinx#13402). The second copy of ``const THEBE_JS_URL`` is a ``SyntaxError`` in the browser's
  console on every page; this drops repeated inline scripts from each page's list.
- Jupyter Book 1.x builds with ``numfig`` on whatever ``_config.yml`` says (its default configuration wins over the
  book's ``numfig: false``). The book's figures and equations carry the paper's numbers in their captions and
  ``\tag``s; a running number of the book's own beside them (Fig. 14 for the paper's Fig. 6) would be in the text,
  in the search results and in what a screen reader reads. This turns the numbering off.
"""

from __future__ import annotations


def _drop_repeated_inline_scripts(app, pagename, templatename, context, doctree) -> None:
    scripts = context.get("script_files")
    if not scripts:
        return
    seen, kept = set(), []
    for script in scripts:
        body = getattr(script, "attributes", {}).get("body") if not isinstance(script, str) else None
        if not getattr(script, "filename", None) and body is not None:
            if body in seen:
                continue
            seen.add(body)
        kept.append(script)
    context["script_files"] = kept


def _no_figure_numbers(app, config) -> None:
    config.numfig = False


def setup(app):
    app.connect("config-inited", _no_figure_numbers, priority=900)
    app.connect("html-page-context", _drop_repeated_inline_scripts, priority=900)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
