"""Exported programs (ehl_jax._programs): a fresh process runs a solver program from its serialised export; the
exported Stribeck march gives the jitted march's numbers; a damaged entry is rebuilt."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from ehl_jax import _programs

SCRIPT = r"""
import json
import jax
import jax.numpy as jnp
from ehl_jax import _programs

@_programs.exported(static_argnames=("n",))
def poly(x, c, n):
    return {"y": sum(c[k] * x**k for k in range(n)), "dy": sum(k * c[k] * x ** (k - 1) for k in range(1, n))}

out = poly(jnp.linspace(0.0, 1.0, 5), jnp.arange(1.0, 5.0), n=4)
shapes = []  # the output's shapes for tracer arguments, from the same export (no trace of poly)


def probe(x):
    shapes.append(list(poly.shapes(x, jnp.arange(1.0, 5.0), n=4)["dy"].shape))
    return x


jax.jit(probe)(jnp.linspace(0.0, 1.0, 5))
print(json.dumps(dict(y=out["y"].tolist(), dy=out["dy"].tolist(), memo=len(_programs._MEMO),
                      exported=sorted(_programs.EXPORTED), shapes=shapes)))
"""


def _run(env):
    p = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_a_fresh_process_reuses_the_export_and_a_damaged_entry_is_rebuilt(tmp_path):
    env = dict(os.environ, EHL_JAX_CACHE=str(tmp_path), EHL_JAX_EXPORT="1")
    x = np.linspace(0.0, 1.0, 5)
    first = _run(env)
    np.testing.assert_allclose(first["y"], 1 + 2 * x + 3 * x**2 + 4 * x**3, rtol=1e-15)
    np.testing.assert_allclose(first["dy"], 2 + 6 * x + 12 * x**2, rtol=1e-15)
    files = sorted((tmp_path / "programs").glob("*.pkl"))
    assert len(files) == 1 and len(first["exported"]) == 1  # exported (traced) in the first process
    assert first["shapes"] == [[5]]  # fn.shapes of tracers: the export's output shapes
    second = _run(env)
    assert second["exported"] == [] and second["memo"] == 1  # loaded, not traced
    assert second["shapes"] == [[5]]
    assert second["y"] == first["y"] and second["dy"] == first["dy"]
    files[0].write_bytes(b"not a program")
    third = _run(env)
    assert len(third["exported"]) == 1 and third["y"] == first["y"]
    assert files[0].stat().st_size > 100


@pytest.mark.slow  # two compiles of the march (exported and jitted), ~70 s
def test_exported_stribeck_march_gives_the_jitted_numbers(monkeypatch, tmp_path):
    import ehl_jax as ej

    case, speeds, num = ej.Case.preset("default"), np.geomspace(1e-4, 1.0, 6), ej.Numerics(n_cells=80)
    plain = ej.stribeck(case, speeds, numerics=num)  # EHL_JAX_EXPORT=0 (tests/conftest.py): the jitted march
    monkeypatch.setenv("EHL_JAX_EXPORT", "1")
    monkeypatch.setenv("EHL_JAX_CACHE", str(tmp_path))
    n0 = len(_programs.EXPORTED)
    exp = ej.stribeck(case, speeds, numerics=num)
    assert len(_programs.EXPORTED) > n0  # the march ran from its export
    np.testing.assert_allclose(np.asarray(exp.mu), np.asarray(plain.mu), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(exp.min_gap), np.asarray(plain.min_gap), rtol=1e-10)


@pytest.mark.slow  # two compiles of the transient march (exported and jitted)
def test_exported_transient_march_gives_the_jitted_numbers(monkeypatch, tmp_path):
    import ehl_jax as ej

    case, num = ej.Case.preset("default"), ej.Numerics(n_cells=80)
    kin = ej.Sinus(amplitude=0.5, frequency=1.0)
    plain = ej.transient(case, kin, 0.05, numerics=num, progress=False, error_check=False)
    monkeypatch.setenv("EHL_JAX_EXPORT", "1")
    monkeypatch.setenv("EHL_JAX_CACHE", str(tmp_path))
    n0 = len(_programs.EXPORTED)
    exp = ej.transient(case, kin, 0.05, numerics=num, progress=False, error_check=False)
    assert len(_programs.EXPORTED) > n0  # the march ran from its export
    assert exp.steps == plain.steps
    np.testing.assert_allclose(np.asarray(exp.mu), np.asarray(plain.mu), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(exp.min_gap), np.asarray(plain.min_gap), rtol=1e-10)


GRADIENT_SCRIPT = r"""
import json, sys
import jax.numpy as jnp
import ehl_jax as ej
from ehl_jax import _programs
from ehl_jax.solvers.transient import _compiled, _graph, _scheme

case, num, kin = ej.Case.preset("default"), ej.Numerics(n_cells=80), ej.Sinus(amplitude=0.5, frequency=1.0)
r0 = ej.transient(case, kin, 0.02, numerics=num, progress=False, error_check=False)


def mean_mu(c):
    r = ej.transient(c, kin, 0.02, numerics=num, time_grid=r0.time_grid, length_scale=r0.ell, progress=False,
                     error_check=False)
    return jnp.mean(r.mu)


n0 = len(_programs.EXPORTED)
val, g = ej.value_and_grad(mean_mu, case, ("tau_contact", "viscosity", "h_rms"))
# the jitted (tracing) versions of the programs a reverse-mode run uses: never called where the exports serve
jitted = dict(march=_compiled._march, cotangents=_compiled._cotangents_flat.jitted, dry=_graph._dry_state.jitted,
              dry_vjp=_graph._dry_state_vjp.jitted, point=_scheme._point.jitted,
              point_vjp=_scheme._point_vjp.jitted, no_factors=_compiled._factor_zeros.jitted)
print(json.dumps(dict(val=float(val), g={k: float(v) for k, v in g.items()},
                      traced={k: f._cache_size() for k, f in jitted.items()},
                      exported_by_gradient=len(_programs.EXPORTED) - n0)))
"""


@pytest.mark.slow  # three processes that each compile a transient's march and its adjoint, ~2 min
def test_a_fresh_process_differentiates_a_transient_on_exported_programs(tmp_path):
    """Reverse mode of a transient in a fresh process: the march, its adjoint, the dry start (its implicit-function
    adjoint) and the point values run from their exports, nothing is traced; the gradient is the one of the
    jitted programs (``EHL_JAX_EXPORT=0``)."""

    def run(export):
        env = dict(os.environ, EHL_JAX_CACHE=str(tmp_path), EHL_JAX_EXPORT=export)
        p = subprocess.run([sys.executable, "-c", GRADIENT_SCRIPT], env=env, capture_output=True, text=True,
                           timeout=900)
        assert p.returncode == 0, p.stderr[-3000:]
        return json.loads(p.stdout.strip().splitlines()[-1])

    first, second, plain = run("1"), run("1"), run("0")
    assert first["exported_by_gradient"] > 0 and second["exported_by_gradient"] == 0
    assert all(n == 0 for n in first["traced"].values()), first["traced"]
    assert all(n == 0 for n in second["traced"].values()), second["traced"]
    assert plain["traced"]["march"] > 0  # the jitted path, for comparison
    assert second["val"] == first["val"] and second["g"] == first["g"]
    assert plain["val"] == pytest.approx(first["val"], rel=1e-12)
    for k, v in plain["g"].items():
        assert first["g"][k] == pytest.approx(v, rel=1e-9), k


PREPARE_SCRIPT = r"""
import json, threading, time
import jax, jax.numpy as jnp
from ehl_jax import _programs

@_programs.exported(static_argnames=("n",))
def poly(x, c, n):
    return sum(c[k] * x**k for k in range(n))

x, c = jnp.linspace(0.0, 1.0, 5), jnp.arange(1.0, 5.0)
poly.prepare(jax.ShapeDtypeStruct(x.shape, x.dtype), c, n=4)
poly.prepare(jax.ShapeDtypeStruct(x.shape, x.dtype), c, n=4)  # in flight: no second thread
threads = [t.name for t in threading.enumerate() if t.name.startswith("ehl_jax-prepare")]
y = poly(x, c, n=4)
other = poly(x, c, n=3)  # not prepared: the export's own call
print(json.dumps(dict(y=y.tolist(), other=other.tolist(), threads=len(threads), runs=len(_programs.PREPARED_RUNS),
                      exported=len(_programs.EXPORTED))))
"""


def test_a_prepared_program_is_compiled_in_the_background_and_serves_the_call(tmp_path):
    env = dict(os.environ, EHL_JAX_CACHE=str(tmp_path), EHL_JAX_EXPORT="1")
    p = subprocess.run([sys.executable, "-c", PREPARE_SCRIPT], env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    x = np.linspace(0.0, 1.0, 5)
    np.testing.assert_allclose(out["y"], 1 + 2 * x + 3 * x**2 + 4 * x**3, rtol=1e-15)
    np.testing.assert_allclose(out["other"], 1 + 2 * x + 3 * x**2, rtol=1e-15)
    assert out["threads"] <= 1 and out["runs"] == 1 and out["exported"] == 2


RUNNER_SCRIPT = r"""
import json
import jax
import jax.numpy as jnp
import numpy as np
from ehl_jax import _programs

@_programs.exported()
def poly(x, c):
    return c[0] + c[1] * x + c[2] * x**2

import logging

c = jnp.arange(1.0, 4.0)
compiles = []


class Log(logging.Handler):
    def emit(self, record):
        msg = record.getMessage()
        if msg.startswith("Finished XLA compilation of jit(call"):  # the exported program's, not eager ops'
            compiles.append(msg)


logging.getLogger("jax").addHandler(Log())
jax.config.update("jax_log_compiles", True)
a = poly(jnp.linspace(0.0, 1.0, 5), c)  # an array computed on the device
n_first = len(compiles)
b = poly(jax.device_put(np.linspace(0.0, 1.0, 5)), c)  # one put there from the host
d = poly(np.linspace(0.0, 1.0, 5), c)  # a numpy array
print(json.dumps(dict(a=a.tolist(), b=b.tolist(), d=d.tolist(), first=n_first, later=len(compiles) - n_first,
                      runners=len(getattr(_programs, "_RUNNERS", {})))))
"""


def test_an_exported_program_is_compiled_once_per_process_whatever_its_arguments_placement(tmp_path):
    """One compiled executable per program and process: arguments computed on the device, put there from the host
    or given as numpy arrays all run on it (``exp.call`` would be lowered and fetched again for each new such
    signature: ~0.7 s for the transient march)."""
    env = dict(os.environ, EHL_JAX_CACHE=str(tmp_path), EHL_JAX_EXPORT="1")
    p = subprocess.run([sys.executable, "-c", RUNNER_SCRIPT], env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    x = np.linspace(0.0, 1.0, 5)
    for k in ("a", "b", "d"):
        np.testing.assert_allclose(out[k], 1 + 2 * x + 3 * x**2, rtol=1e-15)
    assert out["first"] >= 1 and out["later"] == 0 and out["runners"] == 1, out


PREFETCH_SCRIPT = r"""
import json, sys
import jax.numpy as jnp
from ehl_jax import _programs

@_programs.exported()
def poly(x, c):
    return c[0] + c[1] * x + c[2] * x**2

poly.prefetch()  # the program of this function's last call in an earlier process, if any
threads = [t for t in __import__("threading").enumerate() if t.name.startswith("ehl_jax-prefetch")]
y = poly(jnp.linspace(0.0, 1.0, int(sys.argv[1])), jnp.arange(1.0, 4.0))
print(json.dumps(dict(y=y.tolist(), threads=len(threads), prepared=len(_programs.PREPARED_RUNS))))
"""


def test_a_fresh_process_prefetches_the_program_of_the_last_call(tmp_path):
    """``fn.prefetch()`` loads and compiles, in the background, the program of the function's most recent call in
    an earlier process (its key is noted in the cache folder): the first process has none to fetch, the second
    runs its call on the prefetched executable, a call of another shape falls back to its own program."""
    env = dict(os.environ, EHL_JAX_CACHE=str(tmp_path), EHL_JAX_EXPORT="1")

    def run(n):
        p = subprocess.run([sys.executable, "-c", PREFETCH_SCRIPT, str(n)], env=env, capture_output=True, text=True,
                           timeout=300)
        assert p.returncode == 0, p.stderr[-3000:]
        return json.loads(p.stdout.strip().splitlines()[-1])

    first, second, other = run(5), run(5), run(7)
    for out, n in ((first, 5), (second, 5), (other, 7)):
        x = np.linspace(0.0, 1.0, n)
        np.testing.assert_allclose(out["y"], 1 + 2 * x + 3 * x**2, rtol=1e-15)
    assert (first["threads"], first["prepared"]) == (0, 0)
    assert (second["threads"], second["prepared"]) == (1, 1)
    assert other["prepared"] == 0  # the prefetched program (5 points) does not serve 7 points
