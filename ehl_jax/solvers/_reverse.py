"""Reverse-mode-only differentiation: a flag that :func:`ehl_jax.value_and_grad` (``mode="reverse"``) sets while it
differentiates, so that a solver may answer with a ``custom_vjp`` of its own (a hand-written implicit-function
adjoint on exported programs: nothing traced under ``jax.linearize``) instead of its general implicit JVP, which
also serves ``jax.jvp``. A ``custom_vjp`` cannot be differentiated in forward mode, so it is used only where the
caller says that none will be asked for."""

from __future__ import annotations

import contextlib
import contextvars

_REVERSE_ONLY = contextvars.ContextVar("ehl_jax_reverse_only", default=False)


@contextlib.contextmanager
def reverse_only():
    """Within the block, differentiation is reverse mode (``jax.grad``/``jax.vjp``), never ``jax.jvp``."""
    token = _REVERSE_ONLY.set(True)
    try:
        yield
    finally:
        _REVERSE_ONLY.reset(token)


def is_reverse_only() -> bool:
    return _REVERSE_ONLY.get()
