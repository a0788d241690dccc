"""Sliding kinematics v(t) of the flat (m/s, s) for transient runs: small equinox pytrees with a JAX-traceable v(t).

Every kinematics has ``v(t)`` (also ``__call__``), vectorised over an array of times and traceable by ``jax.jit`` /
``jax.grad`` (so gradients with respect to its parameters exist), and ``breakpoints(t_end)``: the times in
[0, t_end] of its corners, jumps and zero crossings, which the transient solver makes nodes of its time grid.

* :class:`Sinus` — v = A sin(2πft + φ) (seed Fig. 6a, §3.3; spec §10.3);
* :class:`MultiRamp` — the seed's linear multi-ramp (Fig. 6b, spec §10.3): 0 → v_max on [0, t0], constant until t1,
  linear down to 0 on [t1, t2] (a jump when t2 = t1), at rest until t3, then a second ramp of duration t0 from t3
  and constant v_max after it;
* :class:`AccelDecel` — v = a t up to v_max, then down with the same |a| to rest (seed §3.4, Figs. 10–12);
* :class:`Piecewise` — piecewise linear through (times, speeds); a repeated time is a jump;
* :class:`Constant` — v = speed for t > 0 (from rest at t = 0: a jump at the start).

At a jump the speed is continuous from the left: v(t_jump) is the value before the jump, so a time step that ends
just after t_jump sees the new speed (the implicit step takes the jump at its start).

Any Python callable ``v(t)`` can be used instead (wrapped by :func:`as_kinematics` into :class:`Function`); give its
breakpoints explicitly if it has corners (``Function(fn, breaks=(...))``); sign changes of v are found from samples.

``parse_kinematics("sinus:amplitude=1,frequency=1")`` reads the command-line form (see :func:`parse_kinematics`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from . import _config  # noqa: F401
from .errors import ParameterError

__all__ = [
    "KINEMATICS",
    "AccelDecel",
    "Constant",
    "Function",
    "Kinematics",
    "MultiRamp",
    "Piecewise",
    "Sinus",
    "as_kinematics",
    "parse_kinematics",
]


def _num(name: str, value, unit: str, positive: bool = False, nonneg: bool = False) -> None:
    if isinstance(value, jax.core.Tracer):
        return
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, value, unit, "a finite number") from None
    if not math.isfinite(v):
        raise ParameterError(name, value, unit, "a finite number")
    if positive and not v > 0:
        raise ParameterError(name, value, unit, "> 0")
    if nonneg and not v >= 0:
        raise ParameterError(name, value, unit, ">= 0")


def _f(x) -> float:
    return float(np.asarray(x))


class Kinematics(eqx.Module):
    """Base class: ``v(t)`` in m/s for t in s (vectorised, traceable), ``breakpoints(t_end)``."""

    def v(self, t):  # pragma: no cover - abstract
        raise NotImplementedError

    def __call__(self, t):
        return self.v(t)

    def breakpoints(self, t_end: float) -> np.ndarray:
        """Times in [0, t_end] where v has a corner, a jump or a zero crossing (always includes 0)."""
        return np.array([0.0])

    def jumps(self, t_end: float) -> np.ndarray:
        """Interior times in (0, t_end] where v jumps (the solver takes L-stable steps after them; the start t = 0
        is always treated like a jump, since the initial state need not match v(0))."""
        return np.zeros(0)

    def natural_end(self) -> tuple[float, str] | None:
        """The end time (s) a run of this history has when none is given, with the reason in words (two periods
        of a sinus, the end of the second ramp, back at rest, the last point); None where there is no natural end
        (a constant speed, a user function)."""
        return None

    def describe(self) -> str:
        fields = ", ".join(f"{k}={_fmt(getattr(self, k))}" for k in self.__dataclass_fields__ if k != "fn")
        return f"{type(self).__name__.lower()}:{fields}".replace(", ", ",")


def _fmt(x) -> str:
    a = np.asarray(x)
    if a.ndim == 0:
        return f"{float(a):.10g}"
    return ";".join(f"{float(v):.10g}" for v in a.ravel())


def _clip(ts, t_end) -> np.ndarray:
    ts = np.asarray(ts, dtype=float).ravel()
    ts = ts[(ts >= 0) & (ts <= t_end)]
    return np.unique(np.concatenate([[0.0], ts]))


class Sinus(Kinematics):
    """v(t) = amplitude · sin(2π frequency t + phase) (m/s; Hz; rad). Seed §3.3: amplitude 1 m/s, 1 Hz."""

    amplitude: object = 1.0
    frequency: object = 1.0
    phase: object = 0.0

    def __check_init__(self):
        _num("amplitude", self.amplitude, "m/s")
        _num("frequency", self.frequency, "Hz", positive=True)
        _num("phase", self.phase, "rad")

    def v(self, t):
        return self.amplitude * jnp.sin(2.0 * jnp.pi * self.frequency * jnp.asarray(t) + self.phase)

    def breakpoints(self, t_end):
        f, ph = _f(self.frequency), _f(self.phase)
        # zeros of sin(2π f t + φ): t = (kπ − φ)/(2π f)
        k0 = math.ceil(ph / math.pi - 1e-12)
        k1 = math.floor((2 * math.pi * f * t_end + ph) / math.pi + 1e-12)
        ks = np.arange(k0, k1 + 1)
        return _clip((ks * math.pi - ph) / (2 * math.pi * f), t_end)

    def natural_end(self):
        return 2.0 / _f(self.frequency), "two periods (2/frequency)"



class MultiRamp(Kinematics):
    """The seed's linear multi-ramp (spec §10.3), absolute times in s, v_max in m/s.

    0 → v_max linearly on [0, t0]; constant until t1; linear down to 0 on [t1, t2] (a jump when t2 = t1); at rest
    until t3; a second ramp 0 → v_max on [t3, t3 + t0]; constant afterwards. Needs 0 < t0 ≤ t1 ≤ t2 ≤ t3.
    Seed Fig. 7: t0 = 2 ms or 50 ms, t1 = t0 + 2 s, t2 = t1, t3 = t2 + 10 s.
    """

    v_max: object = 1.0
    t0: object = 0.1
    t1: object = 2.1
    t2: object = 2.1
    t3: object = 12.1

    def __check_init__(self):
        _num("v_max", self.v_max, "m/s")
        _num("t0", self.t0, "s", positive=True)
        for k in ("t1", "t2", "t3"):
            _num(k, getattr(self, k), "s", nonneg=True)
        if not any(isinstance(getattr(self, k), jax.core.Tracer) for k in ("t0", "t1", "t2", "t3")):
            t = [_f(self.t0), _f(self.t1), _f(self.t2), _f(self.t3)]
            for name, a, b in (("t1", t[0], t[1]), ("t2", t[1], t[2]), ("t3", t[2], t[3])):
                if b < a:
                    raise ParameterError(name, b, "s", f">= {a:g} (needs 0 < t0 <= t1 <= t2 <= t3)")

    def v(self, t):
        t = jnp.asarray(t)
        V, t0, t1, t2, t3 = self.v_max, self.t0, self.t1, self.t2, self.t3
        up1 = V * jnp.clip(t / t0, 0.0, 1.0)
        span = jnp.where(t2 > t1, t2 - t1, 1.0)
        down = V * jnp.clip((t2 - t) / span, 0.0, 1.0)
        up2 = V * jnp.clip((t - t3) / t0, 0.0, 1.0)
        return jnp.where(t <= t1, up1, jnp.where(t <= t2, down, jnp.where(t <= t3, 0.0, up2)))

    def breakpoints(self, t_end):
        t0, t1, t2, t3 = (_f(x) for x in (self.t0, self.t1, self.t2, self.t3))
        return _clip([t0, t1, t2, t3, t3 + t0], t_end)

    def jumps(self, t_end):
        t1, t2 = _f(self.t1), _f(self.t2)
        return np.array([t1]) if t2 == t1 and _f(self.v_max) != 0 and 0 < t1 <= t_end else np.zeros(0)

    def natural_end(self):
        return _f(self.t3) + _f(self.t0), "the end of the second ramp (t3 + t0)"


class AccelDecel(Kinematics):
    """v = a t up to v_max (at t_peak = v_max/a), then v_max − a(t − t_peak) down to 0 at 2 t_peak, then rest.
    ``acceleration`` a > 0 in m/s², ``v_max`` in m/s (its sign gives the direction). Seed §3.4: a = 0.02, 0.1,
    0.5 m/s², v_max = 1 m/s."""

    acceleration: object = 0.1
    v_max: object = 1.0

    def __check_init__(self):
        _num("acceleration", self.acceleration, "m/s^2", positive=True)
        _num("v_max", self.v_max, "m/s")
        if not isinstance(self.v_max, jax.core.Tracer) and _f(self.v_max) == 0:
            raise ParameterError("v_max", self.v_max, "m/s", "non-zero")

    @property
    def t_peak(self):
        return jnp.abs(self.v_max) / self.acceleration

    def v(self, t):
        t = jnp.asarray(t)
        tp = self.t_peak
        mag = jnp.where(t <= tp, self.acceleration * t, jnp.abs(self.v_max) - self.acceleration * (t - tp))
        return jnp.sign(self.v_max) * jnp.clip(mag, 0.0, jnp.abs(self.v_max))

    def _t_peak_concrete(self) -> float:
        """t_peak from the concrete fields (numpy: also inside a jit trace, where jnp would make it a tracer)."""
        return abs(_f(self.v_max)) / _f(self.acceleration)

    def breakpoints(self, t_end):
        tp = self._t_peak_concrete()
        return _clip([tp, 2 * tp], t_end)

    def natural_end(self):
        return 2.0 * self._t_peak_concrete(), "back at rest (2 |v_max| / acceleration)"


class Piecewise(Kinematics):
    """Piecewise linear v(t) through the points (times[k], speeds[k]) (s, m/s); constant before the first and
    after the last point. ``times`` must be non-decreasing; a repeated time is a jump (left-continuous)."""

    times: object = (0.0, 1.0)
    speeds: object = (0.0, 1.0)

    def __init__(self, times, speeds):
        t = np.asarray(times, dtype=float) if not isinstance(times, jax.core.Tracer) else times
        s = np.asarray(speeds, dtype=float) if not isinstance(speeds, jax.core.Tracer) else speeds
        if isinstance(t, np.ndarray):
            if t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)):
                raise ParameterError("times", times, "s", "a non-empty 1-D array of finite times")
            if np.any(np.diff(t) < 0):
                raise ParameterError("times", times, "s", "non-decreasing")
        if isinstance(s, np.ndarray) and isinstance(t, np.ndarray):
            if s.shape != t.shape or not np.all(np.isfinite(s)):
                raise ParameterError("speeds", speeds, "m/s", f"{t.size} finite values (one per time)")
        self.times = jnp.asarray(t)
        self.speeds = jnp.asarray(s)

    def v(self, t):
        t = jnp.asarray(t)
        T, S = self.times, self.speeds
        if T.shape[0] == 1:
            return jnp.broadcast_to(S[0], t.shape)
        k = jnp.clip(jnp.searchsorted(T, t, side="left") - 1, 0, T.shape[0] - 2)
        ta, tb, sa, sb = T[k], T[k + 1], S[k], S[k + 1]
        span = tb - ta
        w = jnp.where(span > 0, (t - ta) / jnp.where(span > 0, span, 1.0), 1.0)
        inner = sa + jnp.clip(w, 0.0, 1.0) * (sb - sa)
        return jnp.where(t <= T[0], S[0], jnp.where(t > T[-1], S[-1], inner))

    def breakpoints(self, t_end):
        T, S = np.asarray(self.times), np.asarray(self.speeds)
        zs = [T[k] + (T[k + 1] - T[k]) * S[k] / (S[k] - S[k + 1]) for k in range(len(T) - 1)
              if S[k] * S[k + 1] < 0]
        return _clip(np.concatenate([T, zs]), t_end)

    def jumps(self, t_end):
        T, S = np.asarray(self.times), np.asarray(self.speeds)
        j = [T[k] for k in range(len(T) - 1) if T[k + 1] == T[k] and S[k + 1] != S[k] and 0 < T[k] <= t_end]
        return np.unique(np.asarray(j, dtype=float))

    def natural_end(self):
        last = float(np.asarray(self.times)[-1])
        return (last, "the last point of the history") if last > 0 else None


class Constant(Kinematics):
    """v = speed (m/s) for t > 0, starting from rest: a jump at t = 0 (so v(0) = 0 and the first step jumps)."""

    speed: object = 0.0

    def __check_init__(self):
        _num("speed", self.speed, "m/s")

    def v(self, t):
        t = jnp.asarray(t)
        return jnp.where(t > 0, self.speed, 0.0) + 0.0 * t


class Function(Kinematics):
    """A user function ``fn(t) -> v`` (m/s) with optional known breakpoints ``breaks`` (s)."""

    fn: Callable = eqx.field(static=True)
    breaks: tuple = eqx.field(static=True, default=())

    def v(self, t):
        t = jnp.asarray(t)
        try:
            out = jnp.asarray(self.fn(t), dtype=jnp.float64)
            if out.shape == t.shape:
                return out
        except Exception:  # noqa: BLE001 - not vectorisable: fall back to a loop below
            pass
        if isinstance(t, jax.core.Tracer):
            return jax.vmap(lambda s: jnp.asarray(self.fn(s), dtype=jnp.float64))(t.ravel()).reshape(t.shape)
        tn = np.asarray(t, dtype=float)
        return jnp.asarray(np.vectorize(lambda s: float(self.fn(s)))(tn))

    def breakpoints(self, t_end):
        return _clip(list(self.breaks), t_end)

    def describe(self) -> str:
        return f"function:{getattr(self.fn, '__name__', 'user')}"


class _Canonical(Kinematics):
    """v(t) = A sin(2π f t + φ) + a piecewise-linear part through (times, speeds) (left-continuous at repeated
    times); A and speeds in m/s, f in Hz, φ in rad, times in s: the one form of :class:`Sinus`, :class:`MultiRamp`, :class:`AccelDecel`, :class:`Piecewise` and
    :class:`Constant` that the compiled transient march evaluates, so that one compiled program serves all of them
    (the table is padded to a power of two ≥ 32 knots by repeating the last). Built by :func:`canonical`."""

    amplitude: object
    frequency: object
    phase: object
    table: Piecewise

    def v(self, t):
        t = jnp.asarray(t)
        return self.amplitude * jnp.sin(2.0 * jnp.pi * self.frequency * t + self.phase) + self.table.v(t)


def _padded(times, speeds) -> Piecewise:
    t, s = np.asarray(times, dtype=float), np.asarray(speeds, dtype=float)
    m = max(32, 1 << max(0, math.ceil(math.log2(t.size))))
    return Piecewise(np.concatenate([t, np.full(m - t.size, t[-1])]), np.concatenate([s, np.full(m - t.size, s[-1])]))


def canonical(k: Kinematics) -> Kinematics:
    """The kinematics as :class:`_Canonical` (same v(t)) where it has that form; other kinematics (a user
    :class:`Function`) unchanged. Needs concrete parameters."""
    if isinstance(k, Sinus):
        return _Canonical(jnp.asarray(_f(k.amplitude)), jnp.asarray(_f(k.frequency)), jnp.asarray(_f(k.phase)),
                          _padded([0.0], [0.0]))
    zero = jnp.asarray(0.0)
    if isinstance(k, MultiRamp):
        V, t0, t1, t2, t3 = (_f(x) for x in (k.v_max, k.t0, k.t1, k.t2, k.t3))
        return _Canonical(zero, zero, zero, _padded([0.0, t0, t1, t2, t3, t3 + t0], [0.0, V, V, 0.0, 0.0, V]))
    if isinstance(k, AccelDecel):
        tp, V = k._t_peak_concrete(), _f(k.v_max)
        return _Canonical(zero, zero, zero, _padded([0.0, tp, 2 * tp], [0.0, V, 0.0]))
    if isinstance(k, Piecewise):
        return _Canonical(zero, zero, zero, _padded(np.asarray(k.times), np.asarray(k.speeds)))
    if isinstance(k, Constant):
        return _Canonical(zero, zero, zero, _padded([0.0, 0.0], [0.0, _f(k.speed)]))
    return k


def as_kinematics(k) -> Kinematics:
    """A Kinematics from a Kinematics, a SPEC string (:func:`parse_kinematics`), a number (Constant) or a callable."""
    if isinstance(k, Kinematics):
        return k
    if isinstance(k, str):
        return parse_kinematics(k)
    if isinstance(k, (int, float)) and not isinstance(k, bool):
        return Constant(float(k))
    if callable(k):
        return Function(k)
    raise ParameterError("kinematics", k, "", "a Kinematics (Sinus, MultiRamp, AccelDecel, Piecewise, Constant), "
                                             "a SPEC string like 'sinus:amplitude=1,frequency=1', or a callable v(t)")


#: SPEC names → (class, parameter names in order); aliases map to the same class
KINEMATICS: dict[str, tuple[type, tuple[str, ...]]] = {
    "sinus": (Sinus, ("amplitude", "frequency", "phase")),
    "multiramp": (MultiRamp, ("v_max", "t0", "t1", "t2", "t3")),
    "acceldecel": (AccelDecel, ("acceleration", "v_max")),
    "piecewise": (Piecewise, ("times", "speeds")),
    "constant": (Constant, ("speed",)),
}
_ALIASES = {"sine": "sinus", "sin": "sinus", "ramp": "multiramp", "multi-ramp": "multiramp",
            "accel-decel": "acceldecel", "accel": "acceldecel", "const": "constant"}


def parse_kinematics(spec: str) -> Kinematics:
    """Read ``NAME:key=value,key=value`` (e.g. ``sinus:amplitude=1,frequency=1``,
    ``multiramp:v_max=1,t0=0.002,t1=2.002,t2=2.002,t3=12.002``, ``acceldecel:acceleration=0.1,v_max=1``,
    ``constant:speed=0.01``, ``piecewise:times=0;1;1;2,speeds=0;1;0;0`` — lists separated by ';').
    Omitted keys take the class defaults. Errors name the offending part."""
    valid_names = ", ".join(KINEMATICS)
    s = str(spec).strip()
    name, _, rest = s.partition(":")
    key = name.strip().lower().replace("_", "")
    key = _ALIASES.get(key, key)
    if key not in KINEMATICS:
        raise ParameterError("kinematics", spec, "", f"NAME:key=value,... with NAME one of {valid_names}")
    cls, params = KINEMATICS[key]
    kw: dict = {}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        k, eq, val = item.partition("=")
        k = k.strip()
        if not eq:
            raise ParameterError("kinematics", spec, "", f"key=value pairs, got {item!r}")
        if k not in params:
            raise ParameterError(f"kinematics {key}.{k}", val, "", f"a parameter of {key}: one of {', '.join(params)}")
        try:
            nums = [float(x) for x in val.replace(" ", ";").split(";") if x]
        except ValueError:
            raise ParameterError(f"kinematics {key}.{k}", val, "", "a number (or ';'-separated numbers)") from None
        if not nums:
            raise ParameterError(f"kinematics {key}.{k}", val, "", "a number")
        kw[k] = nums if key == "piecewise" else nums[0]
        if key != "piecewise" and len(nums) != 1:
            raise ParameterError(f"kinematics {key}.{k}", val, "", "a single number")
    if key == "piecewise":
        if "times" not in kw or "speeds" not in kw:
            raise ParameterError("kinematics piecewise", spec, "", "both times=... and speeds=... (';'-separated)")
        return Piecewise(kw["times"], kw["speeds"])
    return cls(**kw)
