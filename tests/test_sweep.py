"""ej.sweep: batched cases under one compiled program, sharded over devices, on Dask, written to Zarr (issue 15).

References: the per-case loop of the public solvers (to 1e-10), one device vs two emulated devices, an in-process
sweep vs a LocalCluster one, and an uninterrupted sweep vs an interrupted-and-resumed one.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import ehl_jax as ej
from ehl_jax.sweeps import (
    FAILED,
    OK,
    PENDING,
    FunctionTask,
    StribeckTask,
    TransientTask,
    as_grid,
    open_sweep,
    sweep,
)

BASE = ej.Case.preset("default")
NUM = ej.Numerics(n_cells=80)
SPEEDS = np.geomspace(1e-5, 1.0, 6)
TASK = StribeckTask(SPEEDS, NUM)
#: two spectral shapes and two radii in one batch: the tables are data, so one program serves both shapes
GRID = {"hurst": [0.8, 0.6], "radius": [2e-3, 6e-3]}
#: eight cases: two chunks of the batch shape (4) compiled by the first test, which the persistent compilation
#: cache then serves to the subprocess and the Dask workers too
GRID8 = {**GRID, "load": [100.0, 150.0]}

pytestmark = pytest.mark.xdist_group("sweep")


@pytest.fixture(scope="module")
def reference():
    """The per-case loop of ej.stribeck over GRID."""
    out = []
    for h in GRID["hurst"]:
        for r in GRID["radius"]:
            res = ej.stribeck(BASE.replace(hurst=h, radius=r), SPEEDS, numerics=NUM)
            out.append({k: np.asarray(getattr(res, k)) for k in TASK.outputs})
    return out


@pytest.fixture(scope="module")
def reference8(reference):
    out = []
    for h in GRID8["hurst"]:
        for r in GRID8["radius"]:
            for w in GRID8["load"]:
                res = ej.stribeck(BASE.replace(hurst=h, radius=r, load=w), SPEEDS, numerics=NUM)
                out.append({k: np.asarray(getattr(res, k)) for k in TASK.outputs})
    return out


def _same(ds, reference, rtol=1e-10):
    assert np.all(ds.status.values == OK)
    for i, ref in enumerate(reference):
        for k in ("mu", "mu_contact", "mu_fluid", "min_gap", "solid_load_ratio"):
            np.testing.assert_allclose(ds[k].values[i], ref[k], rtol=rtol, atol=1e-300, err_msg=f"case {i} {k}")


def test_batch_equals_the_per_case_loop(reference):
    ds = sweep(BASE, grid=GRID, task=TASK, batch=4)
    assert ds.sizes == {"case": 4, "speed": SPEEDS.size}
    assert not ds.alone.values.any()  # all four in one batch program
    _same(ds, reference)
    g = as_grid(ds)
    assert g.mu.dims == ("speed", "hurst", "radius")
    np.testing.assert_allclose(g.mu.sel(hurst=0.6, radius=6e-3).values, reference[3]["mu"], rtol=1e-10)
    assert ds.mu.attrs.get("units") == "-" and ds.min_gap.attrs.get("units") == "m"


def test_store_resumes_an_interrupted_sweep_without_recomputing(tmp_path, monkeypatch, reference8):
    import ehl_jax.sweeps as sw

    grid = GRID8
    store = tmp_path / "s.zarr"
    calls = []
    real = sw.compute_chunk

    def interrupted(task, cases, batch=None):
        calls.append(len(cases))
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(task, cases, batch)

    monkeypatch.setattr(sw, "compute_chunk", interrupted)
    with pytest.raises(KeyboardInterrupt):
        sweep(BASE, grid=grid, task=TASK, batch=4, chunk=4, store=store)
    part = open_sweep(store)
    assert list(part.status.values) == [OK] * 4 + [0] * 4  # the first chunk is complete, the second pending
    with pytest.raises(ej.ParameterError, match="resume"):
        sweep(BASE, grid=grid, task=TASK, batch=4, chunk=4, store=store)
    with pytest.raises(ej.ParameterError, match="same sweep"):
        sweep(BASE, grid={**grid, "radius": [2e-3, 7e-3]}, task=TASK, batch=4, chunk=4, store=store, resume=True)
    calls.clear()
    monkeypatch.setattr(sw, "compute_chunk", lambda t, c, b=None: (calls.append(len(c)), real(t, c, b))[1])
    ds = sweep(BASE, grid=grid, task=TASK, batch=4, chunk=4, store=store, resume=True)
    assert calls == [4]  # only the missing chunk
    _same(ds, reference8)


def test_a_failing_case_is_recorded_and_the_rest_complete():
    def fn(case):
        if float(case.radius) > 5e-3:
            raise ej.ConvergenceError("no film at this radius (test)")
        return {"a": float(case.radius) * 2.0, "b": float(case.h_rms)}

    ds = sweep(BASE, cases=[{"radius": r} for r in (1e-3, 6e-3, 3e-3)], task=FunctionTask(fn, ("a", "b")))
    assert list(ds.status.values) == [OK, FAILED, OK]
    assert "no film at this radius" in str(ds.error.values[1]) and str(ds.error.values[0]) == ""
    np.testing.assert_allclose(ds.a.values[[0, 2]], [2e-3, 6e-3])
    assert np.isnan(ds.a.values[1])  # failed: NaN *and* status FAILED with its message


def test_bad_sweeps_are_loud():
    with pytest.raises(ej.ParameterError, match="grid"):
        sweep(BASE, grid={"radius_mm": [1, 2]}, task=TASK)
    with pytest.raises(ej.ParameterError, match="radius"):
        sweep(BASE, grid={"radius": [-1.0, 2e-3]}, task=TASK)
    with pytest.raises(ej.ParameterError, match="exactly one"):
        sweep(BASE, task=TASK)
    with pytest.raises(ej.ParameterError, match="speeds"):
        StribeckTask([1.0, np.nan])


@pytest.mark.slow  # compiling the vmapped transient march: ~80 s on 2 cores
def test_transient_batch_equals_the_per_case_runs():
    task = TransientTask(ej.Sinus(1.0, 1.0), 0.05, times=11, numerics=NUM, max_steps=512)
    cases = [{"tau_contact": 1e6}, {"tau_contact": 3e6, "viscosity": 0.2}]
    ds = sweep(BASE, cases=cases, task=task, batch=2)
    assert np.all(ds.status.values == OK) and not ds.alone.values.any()
    for i, ch in enumerate(cases):
        r = ej.transient(BASE.replace(**ch), ej.Sinus(1.0, 1.0), 0.05, numerics=NUM, error_check=False)
        ref = np.interp(task.coords, np.asarray(r.t), np.asarray(r.mu))
        np.testing.assert_allclose(ds.mu.values[i], ref, rtol=1e-8, atol=1e-12)


_TWO_DEVICES = textwrap.dedent("""
    import json, sys
    import jax, numpy as np
    import ehl_jax as ej
    from ehl_jax.sweeps import sweep, StribeckTask
    assert len(jax.local_devices()) == 2, jax.local_devices()
    grid = json.loads(sys.argv[1])
    ds = sweep(ej.Case.preset("default"), grid=grid,
               task=StribeckTask(np.geomspace(1e-5, 1.0, 6), ej.Numerics(n_cells=80)), batch=8)
    print(json.dumps({"mu": ds.mu.values.tolist(), "status": ds.status.values.tolist(),
                      "alone": ds.alone.values.tolist()}))
""")


@pytest.mark.slow
def test_two_emulated_devices_equal_one(reference8):
    """A batch of 8 split over two devices (4 each). Runs with the slow tests: the two-device program compiles anew
    in the subprocess (80–180 s on the 2-core machine, a third of the default suite's budget); the default suite
    keeps the batch, resume, failure and cluster tests."""
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    out = subprocess.run([sys.executable, "-c", _TWO_DEVICES, json.dumps(GRID8)], env=env, capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["status"] == [OK] * 8 and not any(got["alone"])
    for i, ref in enumerate(reference8):
        np.testing.assert_allclose(got["mu"][i], ref["mu"], rtol=1e-10)


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as c:
        with distributed.Client(c) as client:
            yield c, client


def test_local_cluster_equals_in_process_and_survives_a_killed_worker(cluster, tmp_path, reference, reference8):
    c, client = cluster
    ds = sweep(BASE, grid=GRID, task=TASK, batch=4, client=client)
    _same(ds, reference)
    # a worker killed while the sweep runs: its chunk is recomputed elsewhere, every case stored once
    import ehl_jax.sweeps as sw

    store = tmp_path / "k.zarr"
    real_done = sw._store.write
    written = []

    def write_then_kill(path, a, result, task):
        real_done(path, a, result, task)
        written.append(a)
        if len(written) == 1:
            pids = client.run(os.getpid)
            victim = sorted(pids)[0]
            os.kill(pids[victim], 9)

    sw._store.write = write_then_kill
    try:
        ds2 = sweep(BASE, grid=GRID8, task=TASK, batch=4, chunk=4, client=client, store=store, worker_timeout=300)
    finally:
        sw._store.write = real_done
    assert sorted(written) == [0, 4]  # every chunk once
    _same(ds2, reference8)


def test_slurm_cluster_job_script_shares_the_cache(tmp_path):
    pytest.importorskip("dask_jobqueue")
    from ehl_jax.sweeps import slurm_cluster

    c = slurm_cluster(cores=4, memory="8GB", walltime="01:00:00", queue="batch", cache=str(tmp_path))
    try:
        script = c.job_script()
    finally:
        c.close()
    assert "--cpus-per-task=4" in script and "-p batch" in script
    assert f"export EHL_JAX_CACHE={tmp_path}" in script and "dask_worker" in script


def test_cli_sweep_and_sweep_plot(tmp_path, reference):
    """The CLI's sweep of GRID (the TOML spec reads the same task) equals the per-case loop; --resume of a complete
    store computes nothing; sweep-plot draws the three maps; a bad spec is one line, exit 2."""
    from ehl_jax.cli import main

    spec = tmp_path / "map.toml"
    spec.write_text('case = "default"\nbatch = 4\n[grid]\nhurst = [0.8, 0.6]\nradius = [2e-3, 6e-3]\n'
                    '[task]\nkind = "stribeck"\nspeeds = "1e-5:1:6"\ncells = 80\n')
    store = tmp_path / "map.zarr"
    assert main(["-q", "sweep", str(spec), "--out", str(store)]) == 0
    _same(open_sweep(store), reference)
    assert main(["-q", "sweep", str(spec), "--out", str(store), "--resume"]) == 0
    assert main(["-q", "sweep", str(spec), "--out", str(store)]) == 2  # exists: needs --resume or --overwrite
    assert main(["-q", "sweep-plot", str(store), "--out", str(tmp_path / "map.png")]) == 0
    assert (tmp_path / "map.png").stat().st_size > 0
    spec.write_text('case = "default"\n[grid]\nradius = [2e-3]\n[task]\nkind = "stribek"\n')
    assert main(["-q", "sweep", str(spec), "--out", str(tmp_path / "x.zarr")]) == 2


def test_a_cluster_without_workers_stops_with_a_timeout(tmp_path):
    """A Dask cluster with no worker left (all died, none restarted) stops the sweep after ``worker_timeout`` with
    a TimeoutError that says so, instead of waiting for ever; nothing is written as finished."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None, silence_logs=40) as c:
        with distributed.Client(c) as client:
            with pytest.raises(TimeoutError, match="no worker"):
                sweep(BASE, grid=GRID, task=TASK, batch=4, client=client, store=tmp_path / "s.zarr",
                      worker_timeout=1)
    assert (open_sweep(tmp_path / "s.zarr").status.values == PENDING).all()
