"""Global JAX configuration: ehl-jax computes in float64 throughout.

Compiled programs are kept on disk (JAX's persistent compilation cache) in ``$EHL_JAX_CACHE/xla`` (default
``~/.cache/ehl_jax/xla``): the solvers' programs take a minute or more to compile, and every CLI call is a
new process. Only when the user has not configured a JAX cache directory already; ``EHL_JAX_XLA_CACHE=0`` turns
it off.
"""

import os
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)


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
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.5)


_persistent_cache()
