"""Gradients for users: differentiate any function of a Case with respect to named fields; fit case parameters to
rig data (:func:`fit`, loaders in :mod:`ehl_jax.fitting.data`); gradient-based design (:mod:`ehl_jax.fitting.design`)."""

from ._optimizers import LevenbergMarquardt, OptaxDescent
from .data import (
    RigData,
    StribeckData,
    TimeSeriesData,
    example_path,
    load_rig_data,
    parse_rig_csv,
    write_rig_csv,
)
from .design import Constraint, DesignResult, optimize_design
from .fit import FitResult, FitWarning, fit
from .grad import grad, value_and_grad
from .model import DIFF_FIELDS, model_stribeck, stribeck_jvp, timeseries_jvp

__all__ = [
    "Constraint",
    "DesignResult",
    "optimize_design",
    "timeseries_jvp",
    "DIFF_FIELDS",
    "FitResult",
    "FitWarning",
    "LevenbergMarquardt",
    "OptaxDescent",
    "RigData",
    "StribeckData",
    "TimeSeriesData",
    "example_path",
    "fit",
    "grad",
    "load_rig_data",
    "model_stribeck",
    "parse_rig_csv",
    "stribeck_jvp",
    "value_and_grad",
    "write_rig_csv",
]
