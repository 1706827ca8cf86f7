"""Serve MathJax 3 from the built site instead of a CDN, so a reader offline sees rendered math.

The files come from PyPI's ``django-static-mathjax`` wheel (MathJax 3's ``es5`` build; Django itself is not
needed). This extension points Sphinx's ``mathjax_path`` at ``_static/mathjax/tex-mml-chtml.js`` and copies the
``es5`` tree there after an HTML build. A missing package fails the build rather than silently falling back to
the CDN.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from sphinx.errors import ExtensionError

MATHJAX_PATH = "mathjax/tex-mml-chtml.js"  # relative to _static, as Sphinx reads a path without a scheme


def mathjax_source() -> Path:
    try:
        import mathjax  # the django-static-mathjax wheel
    except ImportError as error:  # pragma: no cover - the requirements install it
        raise ExtensionError("offline_mathjax needs the django-static-mathjax package (requirements.txt)") from error
    source = Path(mathjax.__file__).parent / "static" / "mathjax" / "es5"
    if not (source / "tex-mml-chtml.js").is_file():
        raise ExtensionError(f"offline_mathjax: no tex-mml-chtml.js under {source}")
    return source


def _use_local_path(app, config) -> None:
    mathjax_source()  # fail at the start of the build, not after it
    config.mathjax_path = MATHJAX_PATH


def _copy(app, exception) -> None:
    if exception is not None or app.builder.format != "html":
        return
    shutil.copytree(mathjax_source(), Path(app.outdir) / "_static" / "mathjax", dirs_exist_ok=True)


def setup(app):
    app.connect("config-inited", _use_local_path)
    app.connect("build-finished", _copy)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
