"""Global JAX configuration: ehl-jax computes in float64 throughout; XLA:CPU flags that shorten compiles.

Compiled programs are kept on disk (JAX's persistent compilation cache) in ``$EHL_JAX_CACHE/xla`` (default
``~/.cache/ehl_jax/xla``): the solvers' programs take a minute or more to compile, and every CLI call is a
new process. Only when the user has not configured a JAX cache directory already; ``EHL_JAX_XLA_CACHE=0`` turns
it off.
"""

import os
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

#: XLA:CPU flags set unless the user's XLA_FLAGS name them (``EHL_JAX_XLA_FLAGS=0``: none), on the jaxlib versions
#: they were measured on (an unknown flag is a fatal error in XLA): XLA:CPU's classic elemental emitters compile the
#: solvers' programs faster than its fusion emitters (a 60-speed Stribeck curve's first call 35-37 s against
#: 41-62 s, 2-core CPU, jax 0.10.2), with the same results and no slower execution. They take effect only when
#: ehl_jax is imported before JAX's CPU backend starts (the first computation).
CPU_FLAGS = {"xla_cpu_use_fusion_emitters": "false"}
CPU_FLAGS_JAXLIB = ((0, 10), (0, 11))  # [from, to) jaxlib (major, minor)


def _cpu_flags():
    if os.environ.get("EHL_JAX_XLA_FLAGS", "1") == "0":
        return
    try:
        import jaxlib

        version = tuple(int(p) for p in jaxlib.__version__.split(".")[:2])
    except (ImportError, ValueError):
        return
    lo, hi = CPU_FLAGS_JAXLIB
    if not lo <= version < hi:
        return
    flags = os.environ.get("XLA_FLAGS", "")
    extra = [f"--{k}={v}" for k, v in CPU_FLAGS.items() if k not in flags]
    if extra:
        os.environ["XLA_FLAGS"] = " ".join([flags, *extra]).strip()


_cpu_flags()


def cache_root() -> Path | None:
    """``$EHL_JAX_CACHE`` (default ``~/.cache/ehl_jax``): tables, XLA programs, exported programs."""
    return Path(os.environ.get("EHL_JAX_CACHE", Path.home() / ".cache" / "ehl_jax"))


def _persistent_cache():
    if os.environ.get("EHL_JAX_XLA_CACHE", "1") == "0" or jax.config.jax_compilation_cache_dir:
        return
    root = cache_root()
    try:
        (root / "xla").mkdir(parents=True, exist_ok=True)
    except OSError:  # read-only home: compile every time
        return
    jax.config.update("jax_compilation_cache_dir", str(root / "xla"))
    # every program that takes a tenth of a second to compile is kept (reading one back takes ~10-70 ms)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.1)


_persistent_cache()
