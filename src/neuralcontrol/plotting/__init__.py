"""Figures: :func:`save_figure` writes citable figure files, and the figures of what the library's functions return:
states and controls of several controllers, a Kuramoto lattice's phases, an ABM's grid and counts, a gLV course,
sourcing orders and conformal bands, with colours named by role (:data:`COLORS`). The flat namespace takes
``save_figure`` only; the figures are called from here, ``neuralcontrol.plotting.states_and_controls(...)``."""

from .colors import COLORS
from .conformal import conformal_bands
from .files import FIGURES_ENV, save_figure
from .inventory import learning_curve_and_path, sourcing_orders
from .kuramoto import controls_and_order, phases_and_map
from .lotka_volterra import glv_courses, glv_parameters
from .predator_prey import abm_counts, abm_snapshot, removal_loss_surface, removal_training
from .trajectories import Trace, states_and_controls

__all__ = ["save_figure"]
