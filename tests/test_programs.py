"""Exported programs (ehl_jax._programs): a fresh process runs the Stribeck march from its serialised export, with
the same numbers as the jitted march; a damaged entry is rebuilt."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

SCRIPT = r"""
import json, sys, time
import numpy as np
import ehl_jax as ej
from ehl_jax import _programs
c = ej.Case.preset("default")
t0 = time.perf_counter()
r = ej.stribeck(c, np.geomspace(1e-4, 1.0, 6), numerics=ej.Numerics(n_cells=80))
print(json.dumps(dict(mu=np.asarray(r.mu).tolist(), seconds=time.perf_counter() - t0,
                      memo=len(_programs._MEMO))))
"""


def _run(env):
    p = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_exported_programs_are_reused_by_a_fresh_process_with_the_same_numbers(tmp_path):
    env = dict(os.environ, EHL_JAX_CACHE=str(tmp_path), EHL_JAX_EXPORT="1")
    first = _run(env)
    files = sorted((tmp_path / "programs").glob("*.pkl"))
    assert len(files) >= 1 and first["memo"] >= 1  # the march (and its start on grids of >= 160 cells)
    second = _run(env)
    assert second["memo"] == first["memo"]
    np.testing.assert_allclose(second["mu"], first["mu"], rtol=1e-12)
    import ehl_jax as ej  # this process runs the jitted march (EHL_JAX_EXPORT=0, tests/conftest.py)

    plain = ej.stribeck(ej.Case.preset("default"), np.geomspace(1e-4, 1.0, 6), numerics=ej.Numerics(n_cells=80))
    np.testing.assert_allclose(np.asarray(plain.mu), first["mu"], rtol=1e-10)
    files[0].write_bytes(b"not a program")  # a damaged entry is rebuilt, not an error
    third = _run(env)
    np.testing.assert_allclose(third["mu"], first["mu"], rtol=1e-12)
    assert files[0].stat().st_size > 100
