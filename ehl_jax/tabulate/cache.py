"""On-disk cache of computed tables, keyed by everything that shapes them.

Location: ``$EHL_JAX_CACHE`` if set, else ``~/.cache/ehl_jax``. Files are ``.npz``; a corrupt or foreign file is
rebuilt, never trusted.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

import numpy as np

#: bump when the table physics or layout changes, so old caches are not used
TABLE_VERSION = "3"


def cache_dir() -> Path:
    d = Path(os.environ.get("EHL_JAX_CACHE", Path.home() / ".cache" / "ehl_jax"))
    d.mkdir(parents=True, exist_ok=True)
    return d


def key_for(*parts) -> str:
    text = "|".join([TABLE_VERSION, *map(repr, parts)])
    return hashlib.sha1(text.encode()).hexdigest()[:20]


def load(key: str) -> dict | None:
    path = cache_dir() / f"table-{key}.npz"
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        if str(data.get("_key", "")) != key:
            return None
        data.pop("_key")
        return {k: (float(v) if v.ndim == 0 else v) for k, v in data.items()}
    except Exception:  # noqa: BLE001 - a broken cache file is simply rebuilt
        return None


def save(key: str, table: dict) -> None:
    path = cache_dir() / f"table-{key}.npz"
    tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
    arrays = {k: np.asarray(v) for k, v in table.items() if np.asarray(v).dtype.kind in "fiub"}
    np.savez(tmp, _key=np.asarray(key), **arrays)
    os.replace(tmp, path)


@functools.cache
def _interp_fingerprint() -> str:
    """Hash of the module that builds the interpolants: saved ones from another version of it are rebuilt."""
    return hashlib.sha1((Path(__file__).parent / "interp.py").read_bytes()).hexdigest()[:16]


def load_tables(key: str):
    """The interpolants (:class:`~ehl_jax.tabulate.interp.Tables`) saved for ``key`` by :func:`save_tables` with
    the same ``interp.py``, or None. Loading them needs neither the table build nor its resampling
    (scipy.interpolate: 0.4 s to import)."""
    path = cache_dir() / f"interp-{key}.pkl"
    if not path.exists():
        return None
    try:
        import pickle

        import jax

        with open(path, "rb") as fh:
            stored_key, tab = pickle.load(fh)
        if stored_key != (key, _interp_fingerprint()):
            return None
        # device_put, not jnp.asarray: the latter compiles a small program per array shape (~30 ms each in a
        # fresh process); the leaves are float64 numpy arrays either way
        return jax.tree_util.tree_map(jax.device_put, tab)
    except Exception:  # noqa: BLE001 - a broken cache file is simply rebuilt
        return None


def save_tables(key: str, tab) -> None:
    """Save the interpolants of ``key`` (their arrays as numpy arrays) beside the table."""
    import pickle

    import jax

    path = cache_dir() / f"interp-{key}.pkl"
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            pickle.dump(((key, _interp_fingerprint()), jax.tree_util.tree_map(np.asarray, tab)), fh)
        os.replace(tmp, path)
    except Exception:  # noqa: BLE001 - not cached: built again next time
        try:
            os.unlink(tmp)
        except OSError:
            pass
