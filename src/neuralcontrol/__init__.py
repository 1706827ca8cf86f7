"""neuralcontrol: the reproducible companion to Böttcher (2025), *Control of dynamical systems with
neural networks*. A flat public namespace over its layers, each of which lists its public names in ``__all__``:
dynamics (systems and their costs), controllers, baselines, training, conformal prediction, plotting and the
book's results. The paper's instances and figures are in :mod:`neuralcontrol.sections`."""

from . import baselines, conformal, controllers, costs, dynamics, plotting, studies, training
from .baselines import *  # noqa: F401,F403
from .conformal import *  # noqa: F401,F403
from .controllers import *  # noqa: F401,F403
from .costs import *  # noqa: F401,F403
from .dynamics import *  # noqa: F401,F403
from .plotting import *  # noqa: F401,F403
from .studies import *  # noqa: F401,F403
from .results import PAPER_VALUES, Results, load_results, project_root, status_of, validate_record
from .training import *  # noqa: F401,F403

__version__ = "0.1.0"

_RESULTS_API = ["PAPER_VALUES", "Results", "load_results", "project_root", "status_of", "validate_record"]

__all__ = ["__version__", *dynamics.__all__, *costs.__all__, *controllers.__all__, *baselines.__all__,
           *training.__all__, *conformal.__all__, *plotting.__all__, *studies.__all__, *_RESULTS_API]
