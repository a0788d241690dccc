"""Design maps at scale: one task (a Stribeck curve, a transient, a user function) over many cases.

``ej.sweep(base, grid={"radius": [...], "h_rms": [...]}, task=ej.StribeckTask(speeds))`` runs the full factorial
(or ``cases=[{...}, ...]``, a list of changes or of Cases). Cases are cut into chunks (store writes, Dask tasks); within a
chunk, cases of one structure (static fields and table shapes; every spectral shape has the same) run as one
``jax.vmap``-ped compiled program, split along the case axis over all local devices (one CPU, several CPU devices,
or GPUs: each device runs its share as its own batch, all dispatched at once). Results form an ``xarray.Dataset`` (see :mod:`._store`), written chunk by chunk to
a Zarr store when ``store=`` is given; ``resume=True`` continues an interrupted sweep where it stopped. A case that
fails is recorded (``status`` 2 and its ``error``), never as a silent NaN, and the rest go on.

With ``client=`` (a ``dask.distributed.Client``) or ``scheduler=ADDRESS`` the chunks run on Dask workers, each
compiling the batch program once (the persistent compilation cache is shared where the file system is); the
caller writes the store, so a worker that dies only costs its chunk's recomputation elsewhere.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..case import FIELDS
from ..errors import ParameterError
from ._run import FAILED, OK, PENDING, compute_chunk
from ._store import open_sweep
from ._tasks import FunctionTask, StribeckTask, TransientTask

__all__ = ["FunctionTask", "StribeckTask", "TransientTask", "as_grid", "compute_chunk", "open_sweep", "slurm_client",
           "slurm_cluster", "sweep",
           "OK", "FAILED", "PENDING"]


def _cases(base, grid, cases):
    """(list of Case, {param: values per case}, grid or None) with every name and value validated."""
    from ..case import Case

    if (grid is None) == (cases is None):
        raise ParameterError("grid/cases", "both" if grid is not None else "neither", "",
                             "exactly one of grid= (a dict of lists) or cases= (a list)")
    if grid is not None:
        if not isinstance(grid, Mapping) or not grid:
            raise ParameterError("grid", grid, "", "a non-empty dict {field: [values]}")
        for k, v in grid.items():
            if k not in FIELDS:
                raise ParameterError("grid", k, "", f"a numeric Case field ({', '.join(FIELDS)})")
            if np.ndim(v) != 1 or len(v) == 0:
                raise ParameterError(f"grid[{k!r}]", v, FIELDS[k][0], "a non-empty list of numbers")
        names = list(grid)
        combos = list(itertools.product(*[list(map(float, grid[k])) for k in names]))
        changes = [dict(zip(names, c)) for c in combos]
        grid_out = {k: [float(x) for x in grid[k]] for k in names}
    else:
        if isinstance(cases, (str, bytes)) or not isinstance(cases, Sequence) or not cases:
            raise ParameterError("cases", cases, "", "a non-empty list of dicts of Case fields, or of Cases")
        if all(isinstance(c, Case) for c in cases):
            changed = sorted({k for c in cases for k in FIELDS if float(getattr(c, k)) != float(getattr(base, k))})
            changes = [{k: float(getattr(c, k)) for k in changed} for c in cases]
            objs = list(cases)
            params = {k: [ch[k] for ch in changes] for k in changed}
            return objs, params, None
        names = sorted({k for c in cases for k in c})
        for k in names:
            if k not in FIELDS:
                raise ParameterError("cases", k, "", f"numeric Case fields ({', '.join(FIELDS)})")
        changes = [{k: float(c.get(k, getattr(base, k))) for k in names} for c in cases]
        grid_out = None
    objs = [base.replace(**ch) for ch in changes]  # validates every value (ParameterError names it)
    params = {k: [ch[k] for ch in changes] for k in (names if grid is None else list(grid))}
    return objs, params, grid_out


def _meta(task, base, params, grid, n) -> dict:
    from .. import __version__

    base_d = base.to_dict()
    if base.psd is not None:
        base_d["psd"] = base.psd.shape_key()
    return dict(task=task.describe(), params=list(params), grid=grid, base_case=base_d, n_cases=n,
                values={k: list(map(float, v)) for k, v in params.items()}, version=__version__)


def sweep(base_case, grid: Mapping | None = None, cases: Sequence | None = None, task=None, *, store=None,
          resume: bool = False, overwrite: bool = False, batch: int | None = None, chunk: int | None = None,
          client=None, scheduler: str | None = None, progress: bool | None = None,
          worker_timeout: float | None = None):
    """Run ``task`` for every case; returns the ``xarray.Dataset`` of the sweep (see the module docstring).

    ``base_case``: the :class:`~ehl_jax.Case` the changes apply to. ``grid``: ``{field: [values]}``, full factorial
    in the dict's order (``as_grid(ds)`` reshapes the result onto it); or ``cases``: a list of ``{field: value}``
    changes (or of Cases). ``task``: :class:`StribeckTask`, :class:`TransientTask` or :class:`FunctionTask`.
    ``store``: a Zarr path written chunk by chunk; an existing one needs ``resume=True`` (continue: only cases
    still pending are computed, and the sweep must be the same) or ``overwrite=True``. ``batch``: cases per
    compiled (vmapped) batch; default 32 on an accelerator and 1 on a CPU, where a vmapped batch runs its Newton
    loops until its slowest member converges and gains nothing from width (benchmarks/sweep.py: 2.2 curves/s at
    batch 1, 1.3 at batch 16, 320 cells on 2 cores). ``chunk``: cases per store write and per Dask task (default
    max(batch, 16)), a multiple of ``batch``. ``client``/``scheduler``: run the chunks on Dask workers.
    ``worker_timeout``: seconds the cluster may have no worker at all before the sweep stops with a TimeoutError
    (None, the default: wait, as for Slurm jobs still in the queue); the finished chunks stay in the store and
    ``resume=True`` continues. ``progress``: a bar over cases (default: on a terminal).
    """
    import xarray as xr  # noqa: F401 - the result type; fail early where it is missing

    from . import _store

    if task is None:
        raise ParameterError("task", None, "", "StribeckTask, TransientTask or FunctionTask")
    if batch is None:
        import jax

        batch = 1 if jax.default_backend() == "cpu" else 32
    if not (isinstance(batch, (int, np.integer)) and batch >= 1):
        raise ParameterError("batch", batch, "", "an integer >= 1")
    chunk = max(int(batch), 16) if chunk is None else chunk
    if not (isinstance(chunk, (int, np.integer)) and chunk >= 1 and chunk % batch == 0):
        raise ParameterError("chunk", chunk, "", f"a positive multiple of batch = {batch}")
    objs, params, grid_out = _cases(base_case, grid, cases)
    n = len(objs)
    meta = _meta(task, base_case, params, grid_out, n)
    ds, enc = _store.skeleton(task, params, meta, chunk)
    todo = np.ones(n, bool)
    if store is not None:
        path = Path(store)
        if path.exists() and resume:
            status = _store.pending(path, meta)
            todo = status == PENDING
        elif path.exists() and not overwrite:
            raise ParameterError("store", str(path), "", "a new path, or resume=True / overwrite=True")
        else:
            _store.create(path, ds, enc)
    chunks = [(a, list(range(a, min(a + chunk, n)))) for a in range(0, n, chunk)]
    chunks = [(a, idx) for a, idx in chunks if todo[idx].any()]

    def done(a, result):
        if store is not None:
            _store.write(store, a, result, task)
        else:
            _store.fill(ds, a, result, task)

    bar = _bar(progress, n, int((~todo).sum()))
    try:
        if client is None and scheduler is None:
            for a, idx in chunks:
                done(a, compute_chunk(task, [objs[i] for i in idx], batch))
                bar.update(len(idx))
        else:
            _on_dask(client, scheduler, task, objs, chunks, batch, done, bar, worker_timeout)
    finally:
        bar.close()
    return _store.open_sweep(store) if store is not None else ds


def _bar(progress, total, initial):
    import sys

    from tqdm import tqdm

    disable = (not sys.stderr.isatty()) if progress is None else not progress
    return tqdm(total=total, initial=initial, unit="case", desc="ehl-jax sweep", disable=disable)


#: how often (s) a Dask sweep checks that its cluster still has workers while it waits for chunks
POLL_S = 5.0


def _on_dask(client, scheduler, task, objs, chunks, batch, done, bar, worker_timeout=None):
    from distributed import Client, wait

    own = client is None
    if own:
        client = Client(scheduler)
    try:
        futures = {client.submit(compute_chunk, task, [objs[i] for i in idx], batch, pure=False): (a, idx)
                   for a, idx in chunks}
        pending, alone_s = set(futures), 0.0
        while pending:
            try:
                finished, pending = wait(pending, timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:  # nothing finished: is anyone left to compute?
                alone_s = 0.0 if client.scheduler_info().get("workers") else alone_s + POLL_S
                if worker_timeout is not None and alone_s >= worker_timeout:
                    raise TimeoutError(
                        f"ej.sweep: the Dask cluster has had no worker for {alone_s:.0f} s with {len(pending)} "
                        "chunk(s) pending; the finished chunks are kept (store=...: resume=True continues)") from None
                continue
            for fut in finished:
                a, idx = futures[fut]
                done(a, fut.result())
                bar.update(len(idx))
    finally:
        if own:
            client.close()


def as_grid(ds):
    """A factorial sweep's dataset with the ``case`` dimension unstacked onto its parameters."""
    meta = json.loads(ds.attrs["ehl_jax_sweep"])
    if not meta.get("grid"):
        raise ParameterError("ds", "a sweep of cases=", "", "a sweep of grid= (a full factorial)")
    return ds.set_index(case=meta["params"]).unstack("case")


def slurm_cluster(cores: int = 8, memory: str = "16GB", walltime: str = "02:00:00", cache: str | None = None,
                  **cluster_options):
    """A ``dask_jobqueue.SLURMCluster`` (extra ``cluster``) of one worker process per job with ``cores`` threads.

    Pass ``queue=``, ``account=``, ``job_extra_directives=[...]``, ``local_directory=`` … through
    ``cluster_options``. Every job exports ``EHL_JAX_CACHE`` (default: this process's cache directory, which must
    be on a shared file system) so the workers share the tables and the compiled programs.
    """
    try:
        from dask_jobqueue import SLURMCluster
    except ImportError:
        raise ImportError("Slurm clusters need the optional extra: pip install 'ehl-jax[cluster]' "
                          "(dask-jobqueue is not installed)") from None
    from .._config import cache_root

    cache = str(cache or cache_root())
    prologue = [*cluster_options.pop("job_script_prologue", []), f"export EHL_JAX_CACHE={cache}"]
    return SLURMCluster(cores=cores, processes=1, memory=memory, walltime=walltime, job_script_prologue=prologue,
                        **cluster_options)


def slurm_client(jobs: int, **options):
    """A ``dask.distributed.Client`` on ``jobs`` Slurm jobs of :func:`slurm_cluster` (``options`` go there)."""
    from distributed import Client

    cluster = slurm_cluster(**options)
    cluster.scale(jobs=jobs)
    return Client(cluster)
