"""Exported programs: the hot jitted solvers, serialised once (``jax.export``) so that a fresh process runs them
without tracing or lowering them again.

A CLI call is a new process. Tracing the Stribeck march and its start (a Newton solve with a structured Jacobian
inside ``lax.scan``) and lowering them to StableHLO takes seconds, every time; the persistent
compilation cache (:mod:`ehl_jax._config`) only covers the XLA compile after that. :func:`exported` wraps a jitted
function so that a *concrete* call (no tracers among its arguments) looks up a serialised export of it in
``$EHL_JAX_CACHE/programs`` — keyed by the function, the package source, the JAX version, the backend, the pytree
structure and static values of the arguments and their shapes and dtypes — and runs that; on a miss it exports,
saves and runs. Calls under ``jax.grad``/``jax.jit``/``jax.vmap`` (tracers) use the jitted function itself, as
does everything when ``EHL_JAX_EXPORT=0``. An entry that cannot be read (a different JAX, a damaged file) is
rebuilt.

``fn.prepare(*specs)`` loads or exports and compiles the program of a later call in a background thread (XLA
compiles and loads without the GIL): the Stribeck curve prepares its march while its start compiles or loads and
runs, so on two cores the two programs' compiles (cold cache) or loads (warm) overlap. The call waits for the
thread and runs the compiled executable it left. ``fn.prefetch()`` does the same for the program of the function's
most recent concrete call in any process (its key is noted in the cache folder), before the caller knows its
arguments. A process compiles each program once, whatever the placement of later arguments.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import os
import pickle
import tempfile
import threading
from pathlib import Path

import flatbuffers  # noqa: F401 - jax.export serialises with it; without it exports fail at the first save
import jax
import jax.numpy as jnp

from . import _config

_MEMO: dict = {}
#: key → compiled executable of a prepared program (:func:`exported`'s ``prepare``)
_COMPILED: dict = {}
#: key → thread preparing it
_PENDING: dict = {}
#: key → compiled executable of a program this process has called: one per key, whatever the commitment or
#: placement of later arguments (``exp.call`` would be traced, lowered and fetched from the compilation cache
#: again for each new such signature: ~0.7 s for the transient march)
_RUNNERS: dict = {}
#: function name → key of its last concrete call in this process (already noted in the cache folder)
_REMEMBERED: dict = {}
#: keys of the calls this process ran on a prepared executable
PREPARED_RUNS: list = []
#: keys of the programs exported (traced and serialised) by this process
EXPORTED: list = []


@functools.cache
def _source_key() -> str:
    """Hash of the package's source files (path, size and modification time of each: a stat, not a read of every
    file, which costs a fresh process ~0.2 s), the JAX version and the backend."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parent
    for p in sorted(root.rglob("*.py")):
        st = p.stat()
        h.update(f"{p.relative_to(root).as_posix()}:{st.st_size}:{st.st_mtime_ns}".encode())
    h.update(jax.__version__.encode())
    h.update(jax.default_backend().encode())
    return h.hexdigest()[:16]


def _folder() -> Path | None:
    root = _config.cache_root()
    if root is None:
        return None
    path = root / "programs"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return path


def enabled() -> bool:
    return os.environ.get("EHL_JAX_EXPORT", "1") != "0"


def exported(static_argnames=()):
    """Decorator: ``jax.jit(fn, static_argnames=...)`` whose concrete calls run a cached ``jax.export`` of it."""
    static_argnames = tuple(static_argnames)

    def wrap(fn):
        jitted = jax.jit(fn, static_argnames=static_argnames)
        name = f"{fn.__module__}.{fn.__qualname__}"

        sig = inspect.signature(fn)

        def _parts(args, kwargs):
            """(leaves, treedef, statics, specs, key) of a call; leaves None where a tracer is among them."""
            bound = sig.bind(*args, **kwargs)
            bound.apply_defaults()
            named = dict(bound.arguments)
            statics = {k: named.pop(k) for k in static_argnames if k in named}
            leaves, treedef = jax.tree_util.tree_flatten(((), named))
            if any(isinstance(x, jax.core.Tracer) for x in leaves):
                return None, treedef, statics, None, None
            leaves = [x if isinstance(x, (jax.Array, jax.ShapeDtypeStruct)) else jnp.asarray(x) for x in leaves]
            specs = [jax.ShapeDtypeStruct(x.shape, x.dtype, weak_type=x.weak_type) for x in leaves]
            key_src = repr((name, _source_key(), str(treedef), sorted((k, repr(v)) for k, v in statics.items()),
                            [(s.shape, str(s.dtype), s.weak_type) for s in specs]))
            return leaves, treedef, statics, specs, hashlib.sha256(key_src.encode()).hexdigest()[:24]

        def _fetch(treedef, specs, statics, key):
            """(export, output tree) from memory, from disk, or exported now; None where not exportable."""
            entry = _MEMO.get(key) or _load(key) or _export(fn, treedef, specs, statics, key)
            if entry is not None:
                _MEMO[key] = entry
            return entry

        def _entry(treedef, specs, statics, key):
            """:func:`_fetch`, after a preparation of the same program in flight has finished."""
            pending = _PENDING.pop(key, None)
            if pending is not None:
                pending.join()
            return _fetch(treedef, specs, statics, key)

        @functools.wraps(fn)
        def call(*args, **kwargs):
            leaves, treedef, statics, specs, key = _parts(args, kwargs)
            if not enabled() or leaves is None:
                return jitted(*args, **kwargs)
            _remember(name, key)
            entry = _entry(treedef, specs, statics, key)
            if entry is None:  # not exportable: the jitted function
                return jitted(*args, **kwargs)
            exp, out_tree = entry
            runner = _COMPILED.get(key)
            if runner is not None:
                try:
                    out = runner(*leaves)
                except (TypeError, ValueError):  # arguments the prepared executable does not take: the export
                    _COMPILED.pop(key, None)
                else:
                    PREPARED_RUNS.append(key)
                    return jax.tree_util.tree_unflatten(out_tree, out)
            runner = _RUNNERS.get(key)
            if runner is None:
                try:
                    runner = _RUNNERS[key] = jax.jit(exp.call).lower(*specs).compile()
                except Exception:  # noqa: BLE001 - the export's own call reports
                    runner = None
            if runner is not None:
                try:
                    return jax.tree_util.tree_unflatten(out_tree, runner(*leaves))
                except (TypeError, ValueError):
                    _RUNNERS.pop(key, None)
            return jax.tree_util.tree_unflatten(out_tree, exp.call(*leaves))

        def prepare(*args, **kwargs):
            """Start loading (or exporting) and compiling the program of a later call in a background thread;
            arguments may be ``jax.ShapeDtypeStruct``. XLA compiles without the GIL: a caller that meanwhile
            compiles or loads another program overlaps the two (two cores: about the shorter one's time saved).
            The later call waits for it. A no-op where the program is ready, being prepared, or disabled."""
            if not enabled():
                return
            leaves, treedef, statics, specs, key = _parts(args, kwargs)
            if leaves is None or key in _COMPILED or key in _PENDING:
                return

            _compile_in_background(key, lambda: _fetch(treedef, specs, statics, key),
                                   f"ehl_jax-prepare-{fn.__qualname__}")

        def prefetch():
            """:func:`prepare` for the program of this function's most recent concrete call in any process (the
            key it left in the cache folder), before the caller knows its arguments: a command that reruns a case
            of the same grid finds the program loaded and compiled. A no-op where there is none or it is ready."""
            if not enabled():
                return
            key = _recent(name)
            if key is None or key in _COMPILED or key in _PENDING or key in _RUNNERS:
                return
            # the lowering of an export loads the LAPACK kernels from scipy.linalg: imported here first, since an
            # import of it racing the caller's own would deadlock on the modules' import locks
            import scipy.linalg  # noqa: F401

            def fetch():
                entry = _MEMO.get(key) or _load(key)
                if entry is not None:
                    _MEMO[key] = entry
                return entry

            _compile_in_background(key, fetch, f"ehl_jax-prefetch-{fn.__qualname__}")

        def shapes(*args, **kwargs):
            """The output's shapes and dtypes (``jax.ShapeDtypeStruct`` leaves) for arguments of these shapes and
            dtypes (arrays, tracers or ``jax.ShapeDtypeStruct``), from the export (loaded, or exported and saved
            now) instead of a trace; None where disabled or not exportable."""
            if not enabled():
                return None

            def spec(x):
                if isinstance(x, (jax.core.Tracer, jax.Array, jax.ShapeDtypeStruct)):
                    a = jax.typeof(x) if not isinstance(x, jax.ShapeDtypeStruct) else x
                    return jax.ShapeDtypeStruct(a.shape, a.dtype, weak_type=a.weak_type)
                return x

            bound = sig.bind(*args, **kwargs)
            named = {k: v if k in static_argnames else jax.tree_util.tree_map(spec, v)
                     for k, v in bound.arguments.items()}
            leaves, treedef, statics, specs, key = _parts((), named)
            if leaves is None:
                return None
            entry = _entry(treedef, specs, statics, key)
            if entry is None:
                return None
            exp, out_tree = entry
            return jax.tree_util.tree_unflatten(
                out_tree, [jax.ShapeDtypeStruct(a.shape, a.dtype, weak_type=a.weak_type) for a in exp.out_avals])

        call.jitted = jitted
        call.shapes = shapes
        call.prepare = prepare
        call.prefetch = prefetch
        return call

    return wrap


def _compile_in_background(key: str, fetch, label: str) -> None:
    """A thread that takes the export of ``key`` (``fetch()``: (export, output tree) or None) and leaves its
    compiled executable in ``_COMPILED``; the program's call waits for it (``_PENDING``)."""

    def work():
        try:
            entry = fetch()
            if entry is None:
                return
            specs = [jax.ShapeDtypeStruct(a.shape, a.dtype, weak_type=a.weak_type) for a in entry[0].in_avals]
            _COMPILED[key] = jax.jit(entry[0].call).lower(*specs).compile()
        except Exception:  # noqa: BLE001 - the call itself loads or exports and reports
            pass

    # not a daemon: an exit (an error, Ctrl-C) waits for the compile instead of tearing XLA down under it
    th = threading.Thread(target=work, name=label, daemon=False)
    _PENDING[key] = th
    th.start()


def _recent_path(name: str) -> Path | None:
    folder = _folder()
    return None if folder is None else folder / f"recent-{hashlib.sha256(name.encode()).hexdigest()[:16]}.txt"


def _remember(name: str, key: str) -> None:
    """Note ``key`` as the most recent program of the function ``name`` (for :func:`exported`'s ``prefetch``)."""
    if _REMEMBERED.get(name) == key:
        return
    _REMEMBERED[name] = key
    path = _recent_path(name)
    if path is None or _recent(name) == key:
        return
    try:
        path.write_text(key)
    except OSError:
        pass


def _recent(name: str) -> str | None:
    path = _recent_path(name)
    try:
        key = path.read_text().strip() if path is not None else ""
    except OSError:
        return None
    return key if len(key) == 24 and all(c in "0123456789abcdef" for c in key) else None


def _load(key):
    folder = _folder()
    if folder is None:
        return None
    path = folder / f"{key}.pkl"
    if not path.is_file():
        return None
    try:
        with open(path, "rb") as fh:
            blob, out_tree = pickle.load(fh)
        return jax.export.deserialize(bytearray(blob)), out_tree
    except Exception:  # noqa: BLE001 - unreadable entry: rebuilt
        return None


def _export(fn, treedef, specs, statics, key):
    box = []

    def flat(*leaves):
        args, kwargs = jax.tree_util.tree_unflatten(treedef, leaves)
        out_leaves, out_tree = jax.tree_util.tree_flatten(fn(*args, **kwargs, **statics))
        box.append(out_tree)
        return out_leaves

    try:
        exp = jax.export.export(jax.jit(flat))(*specs)
        blob = exp.serialize()
    except Exception:  # noqa: BLE001 - e.g. a host callback: not exportable
        return None
    entry = (exp, box[0])
    EXPORTED.append(key)
    folder = _folder()
    if folder is not None:
        try:
            fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
            with os.fdopen(fd, "wb") as fh:
                pickle.dump((bytes(blob), box[0]), fh)
            os.replace(tmp, folder / f"{key}.pkl")
        except Exception:  # noqa: BLE001 - e.g. a pytree that does not pickle: used in this process only
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return entry
