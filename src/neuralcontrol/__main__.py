"""``python -m neuralcontrol reproduce SECTION`` and ``python -m neuralcontrol study NAME``: see
:mod:`neuralcontrol.reproduce`."""

import sys

from .reproduce import main

if __name__ == "__main__":  # Dask's worker processes re-import this module: they must not run the command
    sys.exit(main())
