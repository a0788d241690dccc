import os
import tempfile

import pytest


def _cache_dir() -> str:
    """An isolated table and XLA-program cache for the test session (tests must not depend on a user's cache).

    Under pytest-xdist the workers of one run share one (fresh) directory, so a program compiled by one worker is
    loaded, not compiled again, by the other (JAX's persistent compilation cache; tables are written atomically)."""
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    if run:
        path = os.path.join(tempfile.gettempdir(), f"ehl_jax_cache_{run}")
        os.makedirs(path, exist_ok=True)
        return path
    return tempfile.mkdtemp(prefix="ehl_jax_cache_")


os.environ.setdefault("EHL_JAX_CACHE", _cache_dir())
# The suite is compile-bound: about 85 % of its time is XLA building programs that a test runs a few times. LLVM at
# -O0 cuts that compile by about a third, and XLA:CPU's classic elemental emitters instead of its fusion emitters cut
# the whole suite by a further 30 % (633 s → 446 s on the 2-core CPU), for slower machine code; the arithmetic is
# the same IEEE arithmetic (XLA enables no fast-math at any level). EHL_JAX_TEST_OPT=default keeps XLA's defaults.
if os.environ.get("EHL_JAX_TEST_OPT", "0") != "default":
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_backend_optimization_level=0"
                               " --xla_cpu_use_fusion_emitters=false").strip()
# the tests call the jitted solvers directly: exported programs (ehl_jax._programs) would compile every solver a
# second time (once exported for concrete calls, once jitted for the gradient tests); test_programs.py covers them
os.environ.setdefault("EHL_JAX_EXPORT", "0")

import ehl_jax  # noqa: F401  (x64 on; after EHL_JAX_CACHE is set)

# -- pytest-xdist (``make test`` runs ``-n 2 --dist loadgroup``) ---------------------------------------------------
#: the xdist group of a module (default: the module itself, so a module's compiled programs and module-scoped
#: fixtures are built once, on one worker). test_cli runs with test_transient: its Stribeck run is the same compiled
#: 80-cell march as the transient module's steady curves.
_GROUP = {"test_cli.py": "test_transient.py"}
#: groups scheduled first, heaviest first (each ~3-6 min on 2 cores), so that the two workers start on the two
#: heaviest and the light modules fill in behind
_FIRST = ("test_transient.py", "test_steady.py", "test_sweep.py", "test_robustness.py", "test_fitting.py")


def pytest_collection_modifyitems(config, items):
    def group(item):
        name = item.path.name
        return _GROUP.get(name, name)

    for item in items:
        item.add_marker(pytest.mark.xdist_group(group(item)))
    rank = {g: i for i, g in enumerate(_FIRST)}
    items.sort(key=lambda it: rank.get(group(it), len(rank)))  # stable: the order within a group is kept
