"""``python -m neuralcontrol reproduce SECTION``: see :mod:`neuralcontrol.reproduce`."""

import sys

from .reproduce import main

sys.exit(main())
