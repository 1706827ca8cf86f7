"""``python -m neuralcontrol reproduce SECTION``, ``... study NAME`` and ``... verify [NAME]``: see
:mod:`neuralcontrol.book.reproduce`."""

import sys

from .book.reproduce import main

if __name__ == "__main__":  # Dask's worker processes re-import this module: they must not run the command
    sys.exit(main())
