"""gearmj: the MuJoCo side (model building, matrix extraction, Monte Carlo, CLI)."""

from .extract import extract_system
from .model import GearModel, Integrator, build_model

__all__ = ["GearModel", "Integrator", "build_model", "extract_system"]
