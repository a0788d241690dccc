"""The figure of a fit, under its earlier import path: :func:`ehl_jax.plotting.plot_fit` (the ``ehl-jax fit`` command is
:mod:`ehl_jax.cli.fit`)."""

from ..plotting import plot_fit

__all__ = ["plot_fit"]
