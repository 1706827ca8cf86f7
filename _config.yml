# Jupyter Book 1.x configuration. Build from the repository root: `jupyter-book build .`
title: "neuralcontrol: a reproducible companion to “Control of dynamical systems with neural networks”"  # plain text: the sidebar does not render Markdown
author: neuralcontrol contributors
copyright: "2026"
logo: ""
only_build_toc_files: true   # otherwise Sphinx reads every notebook under the root (.venv, _build)
exclude_patterns: [_build, .venv, "**/.venv*", benchmarks, data, "**.ipynb_checkpoints", README.md, .pytest_cache]

execute:
  # Notebooks are committed executed and the book shows those outputs: `make notebooks` (the first
  # half of `make book`) re-executes them in place, and CI re-executes each once under nbval and
  # compares. The build itself does not execute again ("off"); if you switch it on, a cell that
  # raises still fails the build.
  execute_notebooks: "off"
  raise_on_error: true
  timeout: 1800
  allow_errors: false

parse:
  myst_enable_extensions:
    - amsmath
    - colon_fence
    - dollarmath
    - deflist

bibtex_bibfiles:
  - book/references.bib

repository:
  url: https://github.com/neuralcontrol/neuralcontrol
  branch: main

html:
  use_repository_button: false
  use_issues_button: false
  # every page keeps sphinx-book-theme's download menu: the page's source (.ipynb for a notebook) and a PDF

# Launch buttons on every notebook page. Binder builds from requirements.txt (which installs the package
# itself, "-e ."); on Colab the first, hidden cell of each notebook clones the repository and installs the
# same file. Neither can be exercised offline: tests/test_project.py checks that the build keeps the buttons.
launch_buttons:
  notebook_interface: jupyterlab
  binderhub_url: https://mybinder.org
  colab_url: https://colab.research.google.com
  home_page_in_navbar: true

sphinx:
  extra_extensions:
    - sphinx.ext.autodoc
    - sphinx.ext.napoleon
    - sphinx.ext.intersphinx
    - scorecard
    - offline_mathjax
    - figure_downloads
    - site_fixes
    - benchmarks_table
    - bibliography_style
  local_extensions:
    scorecard: book/_ext
    offline_mathjax: book/_ext
    figure_downloads: book/_ext
    site_fixes: book/_ext
    benchmarks_table: book/_ext
    bibliography_style: book/_ext
  config:
    bibtex_reference_style: author_year
    bibtex_default_style: authoryear  # book/_ext/bibliography_style.py: the list labelled as the text cites
    nb_merge_streams: true
    nb_render_markdown_format: myst  # a cell's Markdown output (the benchmark tables) has pipe tables: CommonMark has none
    numfig: false  # the captions and equations carry the paper's numbers, not a running number of the book's
    suppress_warnings: ["mystnb.unknown_mime_type"]
    intersphinx_mapping: {}
    autodoc_typehints: none  # types are in the docstrings; torch has no inventory offline
    html_show_copyright: true
    html_context:
      default_mode: auto  # else the theme logs "Got invalid theme mode" on a first visit
    html_static_path: [book/_static]
    html_css_files: [book.css]  # prose tables wrap inside the column, stack on a phone; print wraps code
    html_js_files: [tables.js]  # each table cell learns its column name, for the phone layout
