"""One chunk of a sweep: tables, batches of one structure as one ``jax.vmap``-ped program split over the local
devices, and the case-by-case fallback with every repair. Runs in the caller's process or on a Dask worker."""

from __future__ import annotations

import math

import jax
import numpy as np

#: status codes of a case in a sweep
PENDING, OK, FAILED = 0, 1, 2
#: characters of an error message kept in the store
ERROR_CHARS = 300


def _structure(case, tab) -> tuple:
    """Cases with equal structure (static fields, table shapes) run in one compiled batch program."""
    leaves, treedef = jax.tree_util.tree_flatten(tab)
    return (case.placement, case.flow_model, str(treedef), tuple(np.shape(x) for x in leaves))


def _stack(trees):
    return jax.tree_util.tree_map(lambda *xs: np.stack([np.asarray(x) for x in xs]), *trees)


_PROGRAMS: dict = {}


def batch_program(task):
    """The compiled batch program of ``task``: ``jax.jit(jax.vmap(member))`` over the leading (case) axis,
    memoised on the task's key (one trace per task; XLA compiles it once per batch shape and device)."""
    key = task.key()
    if key not in _PROGRAMS:
        _PROGRAMS[key] = jax.jit(jax.vmap(task.member()))
    return _PROGRAMS[key]


def run_batch(task, cases, tabs):
    """Run a stacked batch (leading axis a multiple of the local device count) split evenly over the local
    devices: each device gets its share as its own batch, all dispatched before any is awaited, so the devices
    run concurrently and each runs its own Newton loops. (An SPMD-partitioned program — ``shard_map`` or a
    ``NamedSharding`` of the batch — hangs at run time on emulated CPU devices once a device holds two members
    of the vmapped while-loops; split dispatch does not.) Returns numpy ``(values, converged)``."""
    devs = jax.local_devices()
    fn = batch_program(task)
    n = np.shape(jax.tree_util.tree_leaves(cases)[0])[0]
    share = n // len(devs)
    outs = []
    for k, d in enumerate(devs):
        part = jax.tree_util.tree_map(lambda a: a[k * share:(k + 1) * share], (cases, tabs))
        outs.append(fn(*jax.device_put(part, d)))
    vals = {key: np.concatenate([np.asarray(o[0][key]) for o in outs]) for key in outs[0][0]}
    return vals, np.concatenate([np.asarray(o[1]) for o in outs])


def _message(e: BaseException) -> str:
    text = " ".join(f"{type(e).__name__}: {e}".split())
    return text[:ERROR_CHARS]


def compute_chunk(task, cases, batch: int | None = None) -> dict:
    """Run ``task`` on ``cases`` (a list of :class:`~ehl_jax.Case`).

    Cases of one structure run as batches of ``batch`` (padded by repeating a case, so one compiled program
    serves every batch; default: the chunk's size rounded up to a multiple of the device count). A case the batch
    did not converge, or whose batch failed, is solved alone (``task.run_one``: the full solver with its
    repairs); one that still fails is recorded as failed with its message. Returns ``values`` {name: (n, m)},
    ``status`` (n,) int8 (OK/FAILED), ``error`` (n,) messages ('' for OK) and ``alone`` (n,) bool.
    """
    from ..solvers.steady import _anonymous
    from ..tabulate import table_for

    n = len(cases)
    m = 1 if task.coords is None else len(task.coords)
    values = {k: np.full((n, m), np.nan) for k in task.outputs}
    status = np.full(n, PENDING, np.int8)
    error = [""] * n
    alone = np.zeros(n, bool)
    tabs = [None] * n
    for i, c in enumerate(cases):
        try:
            tabs[i] = table_for(c)
        except Exception as e:  # noqa: BLE001 - recorded, the rest go on
            status[i], error[i] = FAILED, _message(e)

    def store(i, vals) -> bool:
        row = {k: np.reshape(np.asarray(vals[k], dtype=float), (m,)) for k in task.outputs}
        if not all(np.all(np.isfinite(v)) for v in row.values()):
            return False
        for k, v in row.items():
            values[k][i] = v
        status[i] = OK
        return True

    if task.member is not None:
        groups: dict = {}
        for i in range(n):
            if status[i] == PENDING:
                groups.setdefault(_structure(cases[i], tabs[i]), []).append(i)
        n_dev = len(jax.local_devices())
        size = batch or n
        size = max(n_dev, int(math.ceil(size / n_dev)) * n_dev)
        for idx in groups.values():
            for a in range(0, len(idx), size):
                part = idx[a:a + size]
                padded = part + [part[-1]] * (size - len(part))
                try:
                    cs = _stack([_anonymous(cases[i]) for i in padded])
                    ts = _stack([tabs[i] for i in padded])
                    vals, ok = run_batch(task, cs, ts)
                except Exception:  # noqa: BLE001 - a failing member fails its batch: solved one by one below
                    continue
                for j, i in enumerate(part):
                    if ok[j]:
                        store(i, {k: v[j] for k, v in vals.items()})
    for i in range(n):
        if status[i] != PENDING:
            continue
        alone[i] = task.member is not None
        try:
            if not store(i, task.run_one(cases[i], tabs[i])):
                status[i], error[i] = FAILED, "non-finite output"
        except Exception as e:  # noqa: BLE001 - recorded, the rest go on
            status[i], error[i] = FAILED, _message(e)
    return dict(values=values, status=status, error=error, alone=alone)
