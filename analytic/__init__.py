"""Frequency-domain method of the paper (Eqs. 11-17): pure numpy/scipy, no MuJoCo."""

from .modes import ModalResult, modes
from .params import GearParams, ParameterError
from .system import DOFS, LinearSystem, eq11_system, error_force

__all__ = [
    "DOFS", "GearParams", "LinearSystem", "ModalResult", "ParameterError",
    "eq11_system", "error_force", "modes",
]
