"""Controllers: NNCs, their output maps, and straight-through estimators for integer controls."""

from .inventory_policies import BaseStockPolicy, CappedDualIndexPolicy, InitialInventory, InventoryNNC
from .ensemble import NNCEnsemble
from .nnc import NNC, mlp
from .nodec import NODEC
from .outputs import ClampBound, SigmoidBound
from .removal import RemovalNNC, removal_control
from .ste import BoundedInteger, FloorPositivePart, RoundSTE, floor_positive_part, round_ste

__all__ = [
    "BaseStockPolicy",
    "CappedDualIndexPolicy",
    "InitialInventory",
    "InventoryNNC",
    "NNC",
    "NNCEnsemble",
    "NODEC",
    "RemovalNNC",
    "removal_control",
    "mlp",
    "SigmoidBound",
    "ClampBound",
    "BoundedInteger",
    "FloorPositivePart",
    "RoundSTE",
    "floor_positive_part",
    "round_ste",
]
