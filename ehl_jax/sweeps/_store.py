"""The labelled result of a sweep: an ``xarray.Dataset`` over (case, speed|time), written chunk by chunk to Zarr.

Layout: dimension ``case`` (one entry per case, in sweep order) with every swept parameter as a coordinate
along it; the task's axis (``speed`` in m/s or ``time`` in s); one variable per observable; ``status`` (0 pending,
1 ok, 2 failed), ``error`` (the failure's message, '' otherwise) and ``alone`` (solved outside its batch). A chunk's
observables are written before its status, so a case marked done is complete; an interrupted sweep resumes at
the cases still pending. Attributes: ``ehl_jax_sweep`` (JSON: task, parameters, grid, base case, version).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputFileError, ParameterError
from ._run import ERROR_CHARS, PENDING

UNITS = {"speed": "m/s", "time": "s", "mu": "-", "mu_contact": "-", "mu_fluid": "-", "solid_load_ratio": "-",
         "contact_width": "m", "contact_area_ratio": "-", "min_gap": "m", "central_gap": "m", "u0": "m",
         "sliding_speed": "m/s", "mu_drive": "-"}


def skeleton(task, params: dict, meta: dict, chunk: int):
    """The empty dataset (NaN observables, every case pending) and its Zarr encoding."""
    import xarray as xr

    n = len(next(iter(params.values()))) if params else meta["n_cases"]
    coords = {"case": np.arange(n)}
    for k, v in params.items():
        coords[k] = (("case",), np.asarray(v, dtype=float))
    dims = ("case",) if task.coords is None else ("case", task.axis)
    if task.coords is not None:
        coords[task.axis] = np.asarray(task.coords, dtype=float)
    shape = (n,) if task.coords is None else (n, len(task.coords))
    data = {k: (dims, np.full(shape, np.nan), {"units": UNITS.get(k, "")}) for k in task.outputs}
    data["status"] = (("case",), np.zeros(n, np.int8), {"meaning": "0 pending, 1 ok, 2 failed"})
    data["error"] = (("case",), np.full(n, "", dtype=f"<U{ERROR_CHARS}"))
    data["alone"] = (("case",), np.zeros(n, bool), {"meaning": "solved outside its batch (with repairs)"})
    ds = xr.Dataset(data, coords=coords, attrs={"ehl_jax_sweep": json.dumps(meta)})
    enc = {k: {"chunks": (chunk,) + shape[1:]} for k in task.outputs}
    enc.update({k: {"chunks": (chunk,)} for k in ("status", "error", "alone")})
    return ds, enc


def create(path, ds, enc) -> None:
    import zarr  # noqa: F401 - xarray's Zarr backend; a missing install fails here, before any case is computed

    ds.to_zarr(str(path), mode="w", encoding=enc, zarr_format=2, consolidated=True)


def pending(path, meta: dict) -> np.ndarray:
    """The status of an existing store whose sweep equals ``meta`` (else a clear error)."""
    import xarray as xr

    try:
        ds = xr.open_zarr(str(path), consolidated=True)
    except Exception as e:  # noqa: BLE001
        raise InputFileError(f"{path}: cannot open as a sweep store ({type(e).__name__}: {e})") from None
    old = json.loads(ds.attrs.get("ehl_jax_sweep", "{}"))
    for key in ("task", "params", "grid", "values", "base_case", "n_cases"):
        if old.get(key) != meta.get(key):
            raise ParameterError("resume", str(path), "",
                                 f"a store of the same sweep (its {key} differs: {old.get(key)!r} vs {meta.get(key)!r})")
    return np.asarray(ds["status"].values)


def write(path, start: int, result: dict, task) -> None:
    """Write one chunk's observables, then its status (the completion mark)."""
    import xarray as xr

    n = len(result["status"])
    region = {"case": slice(start, start + n)}
    dims = ("case",) if task.coords is None else ("case", task.axis)
    vals = {k: (dims, v if task.coords is not None else v[:, 0]) for k, v in result["values"].items()}
    vals["error"] = (("case",), np.asarray(result["error"], dtype=f"<U{ERROR_CHARS}"))
    vals["alone"] = (("case",), np.asarray(result["alone"], bool))
    xr.Dataset(vals).to_zarr(str(path), region={**region, **({} if task.coords is None else {task.axis: slice(None)})},
                             zarr_format=2)
    xr.Dataset({"status": (("case",), np.asarray(result["status"], np.int8))}).to_zarr(
        str(path), region=region, zarr_format=2)


def open_sweep(path):
    """The sweep stored at ``path`` as an ``xarray.Dataset`` (loaded into memory)."""
    import xarray as xr

    if not Path(path).exists():
        raise InputFileError(f"{path}: sweep store not found")
    with xr.open_zarr(str(path), consolidated=True) as ds:
        return ds.load()


def fill(ds, start: int, result: dict, task):
    """The in-memory counterpart of :func:`write`."""
    n = len(result["status"])
    sl = slice(start, start + n)
    for k, v in result["values"].items():
        ds[k][sl] = v if task.coords is not None else v[:, 0]
    ds["status"][sl] = result["status"]
    ds["error"][sl] = np.asarray(result["error"], dtype=f"<U{ERROR_CHARS}")
    ds["alone"][sl] = result["alone"]


__all__ = ["PENDING", "create", "fill", "open_sweep", "pending", "skeleton", "write"]
