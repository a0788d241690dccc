"""ehl-jax: differentiable mean-field elastohydrodynamics of rough soft line contacts.

Implements Scaraggi, Dorogin, Angerhausen, Murrenhoff & Persson, *Elastohydrodynamics for soft solids with surface
roughness: transient effects* (arXiv 1702.02222): Persson contact mechanics, averaged Reynolds equation with flow
factors, friction factors, for steady Stribeck curves and transients. float64 throughout.
"""

from . import _config  # noqa: F401
from .case import Case
from .errors import (
    ConvergenceError,
    ConvergenceWarning,
    EhlError,
    InputFileError,
    ParameterError,
    ValidityWarning,
)
from .fitting import grad, value_and_grad
from .kinematics import AccelDecel, Constant, MultiRamp, Piecewise, Sinus, parse_kinematics
from .line_contact import (
    CHKS,
    Central,
    Complementarity,
    CouetteScheme,
    DenseLU,
    ElasticLU,
    FischerBurmeister,
    LinearSolver,
    Numerics,
    SchurLU,
    Upwind,
    Upwind2,
)
from .presets import PRESETS
from .roughness import SelfAffine, Tabulated, fit_self_affine, from_topography, load_psd_csv
from .solvers.status import RESULTS
from .solvers.steady import SteadyState, StribeckResult, steady, stribeck
from .solvers.transient import TransientResult, TransientState, refine_grid, time_grid, transient
from .tabulate import CaseTables, tables

__version__ = "0.1.0"

__all__ = [
    "Case", "PRESETS", "Numerics", "SelfAffine", "Tabulated", "from_topography", "fit_self_affine",
    "load_psd_csv", "CouetteScheme", "Upwind2", "Upwind", "Central", "Complementarity", "CHKS", "FischerBurmeister",
    "LinearSolver", "ElasticLU", "SchurLU", "DenseLU",
    "tables", "CaseTables", "steady", "stribeck", "SteadyState", "StribeckResult", "RESULTS",
    "grad", "value_and_grad", "transient", "TransientResult", "TransientState", "time_grid", "refine_grid",
    "Sinus", "MultiRamp", "AccelDecel", "Piecewise", "Constant", "parse_kinematics",
    "EhlError", "ParameterError", "InputFileError", "ConvergenceError", "ConvergenceWarning", "ValidityWarning",
    "__version__",
]

# fitting to rig data and gradient-based design
from .fitting import (  # noqa: E402
    FitResult,
    FitWarning,
    LevenbergMarquardt,
    OptaxDescent,
    RigData,
    StribeckData,
    TimeSeriesData,
    fit,
    load_rig_data,
)
from .fitting.design import Constraint, DesignResult, optimize_design  # noqa: E402

__all__ += ["fit", "FitResult", "FitWarning", "LevenbergMarquardt", "OptaxDescent", "load_rig_data", "RigData", "StribeckData", "TimeSeriesData",
            "optimize_design", "Constraint", "DesignResult"]

# design maps at scale: one task over many cases
from .sweeps import FunctionTask, StribeckTask, TransientTask, as_grid, open_sweep, sweep  # noqa: E402

__all__ += ["sweep", "StribeckTask", "TransientTask", "FunctionTask", "open_sweep", "as_grid"]
