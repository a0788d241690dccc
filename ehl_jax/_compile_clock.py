"""Wall time spent tracing, lowering and compiling XLA programs, from JAX's monitoring events.

The command line reports a long first call as "compiling" and "solving" separately: a cold process spends most of
a minute building programs for a sub-second solve, and a message that lumps the two hides where the time goes.
JAX reports each trace, lowering and backend compile as a time span when it ends; nested spans (a jitted function
traced inside another) are merged, so the clock counts wall time, not the sum of the spans.
"""

from __future__ import annotations

import sys
import threading
import time

_EVENTS = (
    "/jax/core/compile/jaxpr_trace_duration",
    "/jax/core/compile/jaxpr_to_mlir_module_duration",
    "/jax/core/compile/backend_compile_duration",
)
_lock = threading.Lock()
_spans: list[tuple[float, float]] = []
_compiles = [0]
_hits = [0]
_registered = [False]


def _listener(event: str, start: float, end: float, **kwargs) -> None:
    if event in _EVENTS:
        with _lock:
            _spans.append((start, end))
            if event == _EVENTS[2]:
                _compiles[0] += 1


def _hit(event: str, **kwargs) -> None:
    if event == "/jax/compilation_cache/cache_hits":
        with _lock:
            _hits[0] += 1


def _register() -> None:
    if not _registered[0]:
        import jax.monitoring

        jax.monitoring.register_event_time_span_listener(_listener)
        jax.monitoring.register_event_listener(_hit)
        _registered[0] = True


def _union_since(t0: float) -> float:
    with _lock:
        spans = sorted((max(a, t0), b) for a, b in _spans if b > t0)
    total, cur_a, cur_b = 0.0, None, None
    for a, b in spans:
        if cur_b is None or a > cur_b:
            if cur_b is not None:
                total += cur_b - cur_a
            cur_a, cur_b = a, b
        else:
            cur_b = max(cur_b, b)
    if cur_b is not None:
        total += cur_b - cur_a
    return total


class Stopwatch:
    """Elapsed wall time of a block and how much of it went to building XLA programs.

    ``with Stopwatch(say, "Stribeck curve") as sw: ...`` prints, on a terminal, a live line every second
    ("Stribeck curve: 12 s, 9 s of it building XLA programs (3 done)"); afterwards ``sw.seconds``, ``sw.compile_seconds``,
    ``sw.programs``, ``sw.cached`` (of them loaded from the persistent cache) and :meth:`split` ("done in 85.2 s:
    78.1 s compiling 5 XLA programs (the slow ones are kept in the cache for the next call), 7.1 s solving").
    """

    def __init__(self, label: str = "", live: bool | None = None, stream=None):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.live = (hasattr(self.stream, "isatty") and self.stream.isatty()) if live is None else live
        self.seconds = self.compile_seconds = 0.0
        self.programs = self.cached = 0

    def __enter__(self):
        _register()
        self.t0 = time.time()
        self._n0, self._h0 = _compiles[0], _hits[0]
        self._stop = threading.Event()
        if self.live:
            self._thread = threading.Thread(target=self._tick, daemon=True)
            self._thread.start()
        return self

    def _read(self):
        return time.time() - self.t0, _union_since(self.t0), _compiles[0] - self._n0

    def _tick(self):
        while not self._stop.wait(1.0):
            el, comp, n = self._read()
            what = f", {comp:.0f} s of it building XLA programs ({n} done)" if comp >= 0.5 else ""
            print(f"\r  {self.label}: {el:.0f} s{what} ...\033[K", end="", file=self.stream, flush=True)

    def __exit__(self, *exc):
        self._stop.set()
        if self.live:
            self._thread.join()
            print("\r\033[K", end="", file=self.stream, flush=True)
        self.seconds, self.compile_seconds, self.programs = self._read()
        self.cached = min(_hits[0] - self._h0, self.programs)
        return False

    def split(self) -> str:
        """The block's time in words, compile and solve apart."""
        if self.compile_seconds < 0.5:
            return f"done in {self.seconds:.1f} s"
        n, s = self.programs, "s" if self.programs != 1 else ""
        if self.cached == 0:
            how = f"compiling {n} XLA program{s} (the slow ones are kept in the cache for the next call)"
        elif self.cached == n:
            how = f"loading {n} XLA program{s} from the cache"
        else:
            how = f"preparing {n} XLA program{s} ({self.cached} loaded from the cache, the rest compiled)"
        return (f"done in {self.seconds:.1f} s: {self.compile_seconds:.1f} s {how}, "
                f"{max(self.seconds - self.compile_seconds, 0.0):.1f} s solving")
