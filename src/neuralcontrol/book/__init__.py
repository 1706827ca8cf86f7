"""The book layer: what is the paper's and the book's rather than the library's.

- :mod:`.sections`: one module per paper section, its instance (``Setup``), its experiment and its plots;
- :mod:`.results`: the paper's values with their tolerances, and the record each notebook writes;
- :mod:`.studies`: the registry of the book's seed studies; :mod:`.views`: what the book shows of their records;
- :mod:`.style`: the book's figure style; :mod:`.tables`: its results tables (:class:`~.tables.Table`);
- :mod:`.schematics`: the paper's schematic figures;
- :mod:`.reproduce`: ``python -m neuralcontrol reproduce SECTION`` and the ``study`` command.

Imports point one way: this layer uses the library (``neuralcontrol``), never the reverse.
"""

from .results import PAPER_VALUES, Results, load_results, project_root, status_of, validate_record
from .style import COLORS, setup_table, use_book_style
from .tables import Table

__all__ = ["PAPER_VALUES", "Results", "load_results", "project_root", "status_of", "validate_record", "COLORS", "setup_table",
           "use_book_style", "Table"]
