"""The line-contact model: grid, elasticity (seed eq. 4), averaged Reynolds (eqs. 5–7), load (eq. 2).

The discretisation choices of :class:`Numerics` are objects: the Couette scheme (:class:`Upwind2`, :class:`Upwind`,
:class:`Central`), the cavitation's NCP function (:class:`CHKS`, :class:`FischerBurmeister`) and the linear solver of
Newton's systems (:class:`ElasticLU`, :class:`SchurLU`, :class:`DenseLU`)."""

from .grid import Numerics
from .linear_solvers import DenseLU, ElasticLU, LinearSolver, SchurLU
from .reynolds import CHKS, Central, Complementarity, CouetteScheme, FischerBurmeister, Upwind, Upwind2

__all__ = ["Numerics", "CouetteScheme", "Upwind2", "Upwind", "Central", "Complementarity", "CHKS",
           "FischerBurmeister", "LinearSolver", "ElasticLU", "SchurLU", "DenseLU"]
