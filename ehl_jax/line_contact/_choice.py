"""The base of the discretisation choices of :class:`~ehl_jax.line_contact.grid.Numerics` (Couette scheme, NCP
function, linear solver): small immutable objects, each reachable by its shorthand name."""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx


def _choose(kind: type, value, field: str):
    """The instance of the ``kind`` subclass named ``value`` (or ``value`` itself if it is one already); an unknown
    name raises :class:`~ehl_jax.errors.ParameterError` naming ``field`` and the accepted names."""
    if isinstance(value, kind):
        return value
    names = {c.name: c for c in kind.choices()}
    if isinstance(value, str) and value in names:
        return names[value]()
    from ..errors import ParameterError

    ok = " or ".join(f"{n!r} ({c.__name__}())" for n, c in names.items())
    raise ParameterError(field, value, "", f"a {kind.__name__}: {ok}")


class _Choice(eqx.Module):
    """A discretisation choice: an immutable, hashable object (a static field of a compiled program), with the
    shorthand ``name``; ``str()`` gives the name."""

    name: ClassVar[str] = ""

    @classmethod
    def choices(cls) -> list:
        """The concrete schemes of this kind, default first."""
        out = []
        for sub in cls.__subclasses__():
            out += ([sub] if sub.name else []) + sub.choices()
        return out

    def __str__(self) -> str:
        return self.name
