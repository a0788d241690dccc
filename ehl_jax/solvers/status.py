"""Status codes of a solve, in the manner of diffrax's ``RESULTS``: an :class:`equinox.Enumeration` whose values
are arrays, so a status leaves ``jax.jit`` and ``jax.vmap`` with the result it belongs to.

``ej.transient(..., throw=False)`` returns a run that stopped early with its status instead of raising
:class:`~ehl_jax.ConvergenceError`; ``result.result == ej.RESULTS.successful`` tests it (under ``jax.vmap`` an
array of codes: ``result.result._value``). The Stribeck curve keeps its per-speed ``converged`` flags and
:attr:`~ehl_jax.StribeckResult.result` gives the codes of the same information.
"""

from __future__ import annotations

import equinox as eqx


class RESULTS(eqx.Enumeration):
    """What became of a solve (the message of each member says why a solve stopped)."""

    successful = ""
    newton_failed = "Newton did not converge at this speed, even after every repair (continuation, sub-steps)"
    step_failed = ("a time step did not converge, even with implicit-Euler sub-steps and the L-stable fallback "
                   "(BDF2)")
    max_steps_reached = "the run reached max_steps accepted steps before t_end"
