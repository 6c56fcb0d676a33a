"""Dynamics: Newton-Euler, Lagrange-Euler (symbolic) and the seed paper's printed forms."""

from backhoe.dynamics.api import *  # noqa: F403
from backhoe.dynamics.api import __all__ as _api_all
from backhoe.dynamics.conventions import CONVENTIONS, Conventions, get_conventions
from backhoe.dynamics.lagrange import latex_terms

__all__ = [*_api_all, "CONVENTIONS", "Conventions", "get_conventions", "latex_terms"]
