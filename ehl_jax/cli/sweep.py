"""``ehl-jax sweep`` and ``ehl-jax sweep-plot``: one task over a parameter grid to a Zarr store, and its maps."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ._common import (
    EXIT_OK,
    Progress,
)


def _configure_sweep(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep: base case, [grid] or cases, [task] (see "
                   "ehl_jax.sweeps.spec)")
    p.add_argument("--out", required=True, metavar="STORE.zarr", help="Zarr store written chunk by chunk")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a Dask scheduler (tcp://host:8786)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted sweep in STORE.zarr")
    p.add_argument("--overwrite", action="store_true", help="replace an existing STORE.zarr")


def cmd_sweep(args: argparse.Namespace) -> int:
    """``ehl-jax sweep``: the sweep of a TOML specification into a Zarr store (resumable)."""
    from ..sweeps import FAILED, sweep
    from ..sweeps.spec import read_spec

    say = Progress(args.quiet)
    spec = read_spec(args.spec)
    ds = sweep(spec.base, grid=spec.grid, cases=spec.cases, task=spec.task, store=args.out, resume=args.resume,
               overwrite=args.overwrite, batch=spec.batch, chunk=spec.chunk, scheduler=args.scheduler, progress=not args.quiet)
    failed = int((ds.status.values == FAILED).sum())
    say(f"wrote {args.out}: {ds.sizes['case']} cases, {failed} failed"
        + (f" (first: case {int(np.argmax(ds.status.values == FAILED))}: "
           f"{ds.error.values[np.argmax(ds.status.values == FAILED)]})" if failed else ""))
    return EXIT_OK


def _configure_sweep_plot(p: argparse.ArgumentParser) -> None:
    p.add_argument("store", metavar="STORE.zarr")
    p.add_argument("--x", default=None, help="swept parameter on the x axis (default: the first)")
    p.add_argument("--y", default=None, help="swept parameter on the y axis (default: the second)")
    p.add_argument("--speed", type=float, default=1.0, help="speed (m/s) of the min-gap map (default 1)")
    p.add_argument("--out", default=None, metavar="PNG", help="figure path (default: STORE.zarr/../sweep.png)")


def cmd_sweep_plot(args: argparse.Namespace) -> int:
    """``ehl-jax sweep-plot``: maps of boundary mu, peak mu and min gap against two swept parameters."""
    from ..plotting import plot_sweep_map
    from ..sweeps import open_sweep

    say = Progress(args.quiet)
    ds = open_sweep(args.store)
    out = Path(args.out) if args.out else Path(args.store).with_suffix(".png")
    plot_sweep_map(ds, out, x=args.x, y=args.y, speed=args.speed)
    say(f"wrote {out}")
    return EXIT_OK
