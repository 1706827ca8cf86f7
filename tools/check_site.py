#!/usr/bin/env python3
"""Check that the built book keeps what lets a reader run it elsewhere and cite its figures.

    .venv/bin/python tools/check_site.py _build/html

For every notebook page of ``_toc.yml``: a Binder and a Colab launch link to that notebook on the repository's
branch, and a download link to the page's ``.ipynb`` whose file the site holds. For every figure with a
``fig-`` label: a PDF and a PNG download link whose files the site holds under ``figures/``. Exit status 1 on
any miss. (The browser check then follows every link for real; this names what must be there.)
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run_notebooks import ROOT, toc_notebooks  # noqa: E402


def main(site: Path) -> int:
    config = yaml.safe_load((ROOT / "_config.yml").read_text())
    repo = config["repository"]["url"].removeprefix("https://github.com/")
    branch = config["repository"]["branch"]
    problems, figures = [], 0
    for notebook in toc_notebooks():
        rel = notebook.relative_to(ROOT).as_posix()
        page = site / rel.replace(".ipynb", ".html")
        if not page.is_file():
            problems.append(f"{rel}: no page {page}")
            continue
        html = page.read_text()
        expected = {
            "Binder": f"https://mybinder.org/v2/gh/{repo}/{branch}?urlpath=lab/tree/{rel}",
            "Colab": f"https://colab.research.google.com/github/{repo}/blob/{branch}/{rel}",
            "download": f"_sources/{rel}",
        }
        for what, href in expected.items():
            if href not in html:
                problems.append(f"{rel}: no {what} link ({href})")
        if not (site / "_sources" / rel).is_file():
            problems.append(f"{rel}: the site lacks _sources/{rel}")
        for label in re.findall(r'<p class="figure-download">Download <code>(fig-[a-z0-9-]+)</code>', html):
            figures += 1
            for ext in ("pdf", "png"):
                if f'href="../figures/{label}.{ext}"' not in html or not (site / "figures" / f"{label}.{ext}").is_file():
                    problems.append(f"{rel}: figure {label} has no served {ext}")
        for label in re.findall(r'<figure[^>]*id="(fig-[a-z0-9-]+)"', html):
            if f"<code>{label}</code>" not in html:
                problems.append(f"{rel}: figure {label} has no download line")
    for problem in problems:
        print(problem)
    print(f"site check: {len(toc_notebooks())} notebooks, {figures} figures with downloads, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else "_build/html")))
