"""The public API: every exported name carries a docstring (the documentation site renders them), and every
package module appears on an API page of the site (mkdocs.yml, docs/api/)."""

import inspect
import pkgutil
import re
from pathlib import Path

import ehl_jax as ej

ROOT = Path(__file__).resolve().parent.parent


def test_every_exported_name_has_a_docstring():
    missing = [n for n in ej.__all__ if not n.startswith("__")
               and (inspect.isclass(getattr(ej, n)) or callable(getattr(ej, n)))
               and not (getattr(ej, n).__doc__ or "").strip()]
    assert not missing, missing


def test_every_module_is_on_an_api_page():
    pages = " ".join(p.read_text() for p in (ROOT / "docs" / "api").glob("*.md"))
    shown = set(re.findall(r"^::: (\S+)", pages, flags=re.M))
    nav = (ROOT / "mkdocs.yml").read_text()
    for p in (ROOT / "docs" / "api").glob("*.md"):
        assert f"api/{p.name}" in nav, p.name
    #: pages that document a package as a whole (its submodules are its commands or its parts)
    whole = {"ehl_jax.cli"}
    #: an import path kept for scripts that use it (it re-exports ehl_jax.plotting.plot_fit)
    alias = {"ehl_jax.fitting.command"}
    missing = [m.name for m in pkgutil.walk_packages(ej.__path__, "ehl_jax.")
               if not any(part.startswith("_") for part in m.name.split(".")[1:])
               and m.name not in alias and not any(m.name.startswith(w + ".") for w in whole)
               and not any(s == m.name or s.startswith(m.name + ".") for s in shown)]
    assert not missing, missing


def test_cpu_flags_are_added_only_where_the_user_set_none_and_on_the_measured_jaxlib(monkeypatch):
    import os

    import jaxlib

    from ehl_jax import _config

    monkeypatch.setattr(jaxlib, "__version__", "0.10.2")
    monkeypatch.delenv("EHL_JAX_XLA_FLAGS", raising=False)
    monkeypatch.setenv("XLA_FLAGS", "--xla_backend_optimization_level=0")
    _config._cpu_flags()
    assert os.environ["XLA_FLAGS"] == "--xla_backend_optimization_level=0 --xla_cpu_use_fusion_emitters=false"
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_use_fusion_emitters=true")  # the user's choice stays
    _config._cpu_flags()
    assert os.environ["XLA_FLAGS"] == "--xla_cpu_use_fusion_emitters=true"
    monkeypatch.delenv("XLA_FLAGS")
    monkeypatch.setenv("EHL_JAX_XLA_FLAGS", "0")  # opted out
    _config._cpu_flags()
    assert "XLA_FLAGS" not in os.environ
    monkeypatch.delenv("EHL_JAX_XLA_FLAGS")
    monkeypatch.setattr(jaxlib, "__version__", "0.11.0")  # not measured there: XLA refuses unknown flags
    _config._cpu_flags()
    assert "XLA_FLAGS" not in os.environ
