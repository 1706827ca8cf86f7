"""Project invariants: the citation's version, the bibliography, the table of contents, figures."""

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest
import yaml

import neuralcontrol as nc
from neuralcontrol import book

ROOT = Path(__file__).resolve().parent.parent


def test_citation_version_matches_package():
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert citation["version"] == nc.__version__
    assert citation["preferred-citation"]["title"] == "Control of dynamical systems with neural networks"


def test_intro_gives_bibtex_for_the_paper_and_the_companion_at_its_version():
    intro = (ROOT / "book" / "intro.md").read_text()
    assert "@misc{bottcher2025controlpaper," in intro and "eprint        = {2510.12810}" in intro
    assert "@software{neuralcontrol," in intro and f"version = {{{nc.__version__}}}" in intro


def bib_keys():
    return re.findall(r"^@\w+\{([^,\s]+),", (ROOT / "book" / "references.bib").read_text(), flags=re.M)


def test_bibliography_has_unique_keys_and_all_paper_entries():
    keys = bib_keys()
    assert len(keys) == len(set(keys))
    assert len(keys) >= 104  # the paper's reference list has 104 entries; the book adds its own


def test_every_citation_in_the_book_resolves():
    keys = set(bib_keys())
    cited = set()
    for path in list((ROOT / "book").glob("*.md")) + list((ROOT / "book").glob("*.ipynb")):
        for group in re.findall(r"\{cite(?::\w+)?\}`([^`]+)`", path.read_text()):
            cited |= {k.strip() for k in group.split(",")}
    assert cited, "the book cites nothing"
    assert cited <= keys, f"unknown keys: {sorted(cited - keys)}"


def test_every_toc_entry_exists():
    toc = yaml.safe_load((ROOT / "_toc.yml").read_text())
    files = [toc["root"]] + [c["file"] for part in toc["parts"] for c in part["chapters"]]
    for f in files:
        assert (ROOT / f"{f}.md").exists() or (ROOT / f"{f}.ipynb").exists(), f


def test_nbval_is_steered_by_cell_tags_not_by_comments_a_reader_sees():
    # nbval's comment markers (# NBVAL_...) show in the book; its cell tags do the same job unseen. Only the
    # tags that nbval knows may appear, so a misspelt tag cannot silently leave a cell unchecked.
    import nbformat

    known = {"nbval-check-output", "nbval-ignore-output", "nbval-skip", "nbval-raises-exception"}
    for path in (ROOT / "book").glob("*.ipynb"):
        for cell in nbformat.read(path, as_version=4).cells:
            assert "NBVAL_" not in cell.source, f"{path.name}: a comment marker in {cell.source[:60]!r}"
            tags = {t for t in cell.metadata.get("tags", []) if t.startswith("nbval")}
            assert tags <= known, f"{path.name}: unknown nbval tags {sorted(tags - known)}"
            assert len(tags) <= 1, f"{path.name}: conflicting nbval tags {sorted(tags)}"
            if "nbval-check-output" in tags:
                # a glue record is a float at full precision: not text that every CPU prints alike
                assert "glue(" not in cell.source, f"{path.name}: a checked cell glues {cell.source[:60]!r}"


def test_no_cell_hides_its_output_with_a_semicolon():
    # Jupyter hides the value of a last line ending in ";", nbval does not: it then sees an output the
    # committed notebook lacks and fails the cell. Assign the value instead.
    import nbformat

    for path in (ROOT / "book").glob("*.ipynb"):
        for cell in nbformat.read(path, as_version=4).cells:
            lines = [l for l in cell.source.strip().splitlines() if l.strip() and not l.strip().startswith("#")]
            if cell.cell_type == "code" and lines:
                assert not lines[-1].rstrip().endswith(";"), f"{path.name}: {lines[-1]!r}"


def test_a_checked_cell_has_the_value_of_its_last_expression_on_record():
    # Jupyter shows the value of a cell's last bare expression; nbval fails a checked cell whose committed
    # outputs lack it (a cell edited after it was executed). Calls that return None show nothing.
    import ast

    import nbformat

    returns_none = {"print", "plt.show", "display"}
    for path in (ROOT / "book").glob("*.ipynb"):
        for cell in nbformat.read(path, as_version=4).cells:
            if "nbval-check-output" not in cell.metadata.get("tags", []):
                continue
            body = ast.parse(cell.source).body
            last = body[-1] if body else None
            shows = isinstance(last, ast.Expr) and not (
                isinstance(last.value, ast.Call) and ast.unparse(last.value.func) in returns_none)
            on_record = any(o.output_type == "execute_result" for o in cell.outputs)
            assert shows == on_record, f"{path.name}: {cell.source[-80:]!r}"


def test_every_figure_has_a_label_and_a_caption_that_names_its_paper_figure():
    import nbformat

    labels = []
    for path in (ROOT / "book").glob("*.ipynb"):
        for cell in nbformat.read(path, as_version=4).cells:
            figure = cell.metadata.get("mystnb", {}).get("figure")
            if figure:
                labels.append(figure["name"])
                assert re.fullmatch(r"fig-[a-z0-9-]+", figure["name"]), (path.name, figure["name"])
                assert figure["caption"].startswith(("Paper Fig.", "Not in the paper")), (path.name, figure["name"])
                # the label is also the file name, so save_figure must be called with it
                assert f'nc.save_figure(fig, "{figure["name"]}")' in cell.source, (path.name, figure["name"])
    assert len(labels) == len(set(labels)), "a figure label is used twice"


def test_save_figure_writes_stable_png_and_pdf(tmp_path):
    book.use_book_style()
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    paths = nc.save_figure(fig, "fig-test", directory=tmp_path)
    first = paths["pdf"].read_bytes()
    nc.save_figure(fig, "fig-test", directory=tmp_path)
    plt.close(fig)
    assert paths["png"].stat().st_size > 0
    assert paths["pdf"].read_bytes() == first  # no creation date: the same figure gives the same file


@pytest.mark.parametrize("label", ["Fig 2", "fig_2", "", "../x"])
def test_save_figure_rejects_unstable_labels(label, tmp_path):
    fig = plt.figure()
    with pytest.raises(ValueError, match="label"):
        nc.save_figure(fig, label, directory=tmp_path)
    plt.close(fig)


def test_the_api_page_documents_exactly_the_public_names():
    # book/api.md is the reference a reader searches: every name of neuralcontrol.__all__ has its entry (data
    # under the module that defines it, for its doc comment), no entry names a top-level object that is not
    # public, and every documented path resolves.
    import importlib

    import neuralcontrol as nc

    api = (ROOT / "book" / "api.md").read_text()
    documented = re.findall(r"\.\. auto(?:class|function|data|module):: (neuralcontrol[\w.]*)", api)
    last = {path.rsplit(".", 1)[-1] for path in documented}
    missing = sorted(set(nc.__all__) - {"__version__"} - last)
    assert not missing, f"public names without an entry in book/api.md: {missing}"
    top = {path.split(".", 1)[1] for path in documented if path.count(".") == 1}
    assert top <= set(nc.__all__), f"book/api.md documents non-public names: {sorted(top - set(nc.__all__))}"
    for path in documented:
        module, _, name = path.rpartition(".")
        try:
            importlib.import_module(path)
        except ImportError:
            assert hasattr(importlib.import_module(module), name), f"book/api.md: {path} does not resolve"


#: The package's layers, lowest first: a module imports only from layers below its own.
LAYERS = [{"_checks"}, {"costs", "conformal", "studies"}, {"dynamics"}, {"controllers"},
          {"baselines", "training"}, {"plotting"}, {"book"}, {"__init__", "__main__"}]
#: The book layer's own order (neuralcontrol.book): the sections build on its style and its results, the registry of
#: studies names the sections, the views read the registry, the command line uses them all.
BOOK_LAYERS = [{"tables"}, {"style", "results"}, {"schematics", "sections"}, {"studies"}, {"views"}, {"reproduce"}, {"__init__"}]


def _package_imports(package=ROOT / "src" / "neuralcontrol"):
    """(file, importing unit, imported unit) for every import between the package's top-level modules and
    subpackages (a unit: ``training``, ``dynamics``, ...)."""
    import ast

    units = {p.stem for p in package.glob("*.py")} | {p.parent.name for p in package.glob("*/__init__.py")}
    for path in package.rglob("*.py"):
        parts = path.relative_to(package).parts
        source = parts[0].removesuffix(".py")
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.ImportFrom) and node.level):
                continue
            if node.level > len(parts):  # the dots lead out of this package (the book layer using the library)
                yield path, source, "neuralcontrol"
                continue
            package_path = list(parts[:-1])[: len(parts) - node.level]  # the package the dots lead to
            target = (package_path + (node.module or node.names[0].name).split("."))[0]
            if target in units and target != source:
                yield path, source, target


def test_imports_point_one_way_down_the_layers():
    rank = {unit: i for i, layer in enumerate(LAYERS) for unit in layer}
    for path, source, target in _package_imports():
        assert source in rank and target in rank, f"{path}: add {source!r} or {target!r} to LAYERS"
        assert rank[target] < rank[source], f"{path.name}: {source} imports {target}, which is not below it"


def test_the_book_layer_imports_point_one_way_and_the_library_never_imports_it():
    rank = {unit: i for i, layer in enumerate(BOOK_LAYERS) for unit in layer}
    for path, source, target in _package_imports(ROOT / "src" / "neuralcontrol" / "book"):
        if target == "neuralcontrol":
            continue
        assert source in rank and target in rank, f"{path}: add {source!r} or {target!r} to BOOK_LAYERS"
        assert rank[target] < rank[source], f"{path.name}: {source} imports {target}, which is not below it"
    import neuralcontrol as nc

    library = [name for name in nc.__all__ if name != "__version__"]
    assert not {"Results", "PAPER_VALUES", "COLORS", "use_book_style", "status_of", "STUDIES"} & set(library)
    assert len(library) <= 110, f"{len(library)} public names: the library's namespace has grown past about 110"
    top = sorted(p.name for p in (ROOT / "src" / "neuralcontrol").glob("*.py"))
    assert len(top) <= 8, f"modules at the package top: {top}"


def test_sections_build_on_the_library_without_solvers_or_optimisers_of_their_own():
    # the paper's instances and glue only: an ODE solver, an optimiser or a quadrature written here would be a
    # second home for what dynamics, baselines and training do
    import ast

    forbidden = ("torch.optim", "torchdiffeq", "scipy.optimize", "scipy.integrate")
    for path in (ROOT / "src" / "neuralcontrol" / "book" / "sections").glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                assert not any(n.startswith(f) for n in names for f in forbidden), f"{path.name} imports {names}"
            if isinstance(node, ast.Attribute):
                assert ast.unparse(node) not in ("torch.optim", "odeint"), f"{path.name}: {ast.unparse(node)}"
