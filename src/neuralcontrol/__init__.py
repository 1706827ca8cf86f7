"""neuralcontrol: the reproducible companion to Böttcher (2025), *Control of dynamical systems with
neural networks*. A flat public namespace over the library's layers, each of which lists its public names in
``__all__``: dynamics (systems and their costs), controllers, baselines, training, conformal prediction, seed
studies and figure files. The book itself (the paper's instances and values, the recorded results, the seed-study
registry, the figure style) is the layer on top, :mod:`neuralcontrol.book`, which nothing here imports."""

from . import baselines, conformal, controllers, costs, dynamics, plotting, studies, training
from .baselines import *  # noqa: F401,F403
from .conformal import *  # noqa: F401,F403
from .controllers import *  # noqa: F401,F403
from .costs import *  # noqa: F401,F403
from .dynamics import *  # noqa: F401,F403
from .plotting import *  # noqa: F401,F403
from .studies import *  # noqa: F401,F403
from .training import *  # noqa: F401,F403

__version__ = "0.1.0"

#: What the library's functions return, raise or use inside, the §4 problem's data and the seed-study engine's internals:
#: importable from their layer (``neuralcontrol.baselines.DPResult``, ``neuralcontrol.studies.code_hash``) and
#: documented there, but not listed in the flat namespace, which lists what a reader calls and builds.
_FROM_THEIR_LAYER = {"AGMResult", "DirectResult", "SweepResult", "DPResult", "PolicyEvaluation", "BaseStockSolution",
                     "CDIGridResult", "MPCResult", "RemovalGridResult", "ABMGradientCheck", "RemovalEvaluation", "ControlledRun",
                     "PhaseEvaluation", "TrainResult", "ClosedLoop", "rk4_step", "holding_and_shortage", "J10_OPTIMUM",
                     "CUBIC_VELOCITY_PROBLEM", "RECORD_KEYS", "provenance", "code_hash", "verification_seeds",
                     "records_origin", "ABMState", "GLVData", "RoundSTE", "DamagedRecords", "conformal_rank",
                     "LIBRARY", "FailedSeeds", "UnverifiableInput", "load_failures", "user_modules"}

__all__ = ["__version__", *(name for layer in (dynamics, costs, controllers, baselines, training, conformal, plotting,
                                                studies) for name in layer.__all__ if name not in _FROM_THEIR_LAYER)]
