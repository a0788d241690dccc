"""The ``ehl-jax`` command line, its output files and the demo driver."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from ehl_jax import Case, cli, demo, io
from ehl_jax.errors import ConvergenceError

TABLE_HEADER = "gap_over_hrms,p_cont_Pa,contact_area_ratio,phi_p,phi_s,phi_f,phi_fs,phi_fp"
STRIBECK_HEADER = "speed_m_s,mu,mu_contact,mu_fluid,solid_load_ratio,contact_area_ratio,min_gap_m,central_gap_m"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _console_script() -> str | None:
    here = Path(sys.executable).with_name("ehl-jax")
    return str(here) if here.exists() else shutil.which("ehl-jax")


def _read(path: Path) -> tuple[str, np.ndarray]:
    header = path.read_text().splitlines()[0]
    _, data = io.read_csv(path)
    return header, data


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got {lines!r}"
    assert lines[0].startswith("ehl-jax: error: "), lines[0]
    return lines[0]


def _assert_png(path: Path) -> None:
    assert path.is_file() and path.stat().st_size > 1000
    assert path.read_bytes()[:8] == PNG_MAGIC


def _fake_result(case, speeds, numerics):
    """A StribeckResult stand-in (so CLI plumbing tests need no solve)."""
    s = np.asarray(speeds, dtype=float)
    n = s.size
    h = float(case.h_rms)
    return SimpleNamespace(
        speed=s, mu=np.full(n, 0.1), mu_contact=np.linspace(0.08, 0.0, n), mu_fluid=np.linspace(0.02, 0.1, n),
        solid_load_ratio=np.linspace(1.0, 0.0, n), contact_area_ratio=np.linspace(0.02, 0.0, n),
        min_gap=np.geomspace(0.5 * h, 20 * h, n), central_gap=np.geomspace(h, 25 * h, n),
    )


# -- presets, help ------------------------------------------------------------------------------------------------
def test_presets_lists_two_tables_with_values(capsys):
    """``ehl-jax presets``: a table of case presets (name, summary, key values in the header's units) and one of
    transient presets (case, kinematics, t_end); every preset listed once, values as in the preset."""
    from ehl_jax.presets import PRESETS
    from ehl_jax.transient_presets import PRESETS as TRANSIENT

    assert cli.main(["presets"]) == 0
    out = capsys.readouterr().out
    case_part, transient_part = out.split("transient presets")
    assert "R mm" in case_part and "h_rms um" in case_part and "t_end s" in transient_part
    rows = {ln.split()[0]: ln.split() for ln in case_part.splitlines()[2:] if ln and not ln.startswith("-")}
    assert set(PRESETS) <= set(rows)
    d = rows["default"]
    assert d[-7:] == ["4", "100", "3", "0.1", "1", "1", "0.8"]  # R mm, w, E MPa, eta, tau1 MPa, h_rms um, H
    assert all(f" {name} " in transient_part or f"\n{name} " in transient_part for name in TRANSIENT)
    assert max(len(ln) for ln in out.splitlines()) < 200


def test_presets_name_and_toml_round_trip(tmp_path, capsys):
    """``presets NAME`` prints the full description and the case; ``--toml`` a case file that reads back through
    Case.from_toml to the same Case (every field, for every preset)."""
    from ehl_jax.presets import PRESETS

    assert cli.main(["presets", "fig9-sinus-1um"]) == 0
    out = capsys.readouterr().out
    assert "sinus:amplitude=1,frequency=1" in out and "t_end: 2 s" in out and "radius" in out
    for name in PRESETS:
        assert cli.main(["presets", name, "--toml"]) == 0
        path = tmp_path / f"{name}.toml"
        path.write_text(capsys.readouterr().out)
        assert Case.from_toml(path) == Case.preset(name), name
    assert cli.main(["presets", "nope"]) == 2
    assert cli.main(["presets", "--toml"]) == 2
    err = capsys.readouterr().err
    assert "nope" in err and "NAME" in err


def test_help_and_missing_command(capsys):
    assert cli.main(["--help"]) == 0
    assert "stribeck" in capsys.readouterr().out
    assert cli.main([]) == 2
    _one_error_line(capsys.readouterr().err)


# -- tables -------------------------------------------------------------------------------------------------------
def test_tables_default(tmp_path, capsys):
    out = tmp_path / "tab"
    assert cli.main(["tables", "default", "--out", str(out)]) == 0
    header, data = _read(out / "tables.csv")
    assert header == TABLE_HEADER
    assert data.shape == (200, 8)
    assert np.all(np.isfinite(data))
    s = data[:, 0]
    assert math.isclose(s[0], 0.05) and math.isclose(s[-1], 20.0) and np.all(np.diff(s) > 0)
    assert np.all(np.diff(data[:, 1]) < 0)  # p_cont decreases with the gap
    _assert_png(out / "tables.png")
    doc = json.loads((out / "case.json").read_text())
    assert doc["case"]["h_rms"] == 1e-6 and doc["case"]["name"] == "default"
    assert doc["ehl_jax_version"] and doc["timestamp"] and doc["command"][:3] == ["ehl-jax", "tables", "default"]
    assert set(doc["files"]) == {"tables.csv", "tables.png", "case.json"}
    err = capsys.readouterr().err
    assert str(out / "tables.csv") in err  # says where the files went
    assert not list(out.glob(".*.tmp"))  # no temporary files left


# -- bad input: exit 2, one line naming the problem -----------------------------------------------------------------
TOML_CASES = {
    "malformed": ("h_rms = = 1e-6\n", "malformed TOML"),
    "unknown_key": ("bogus_key = 1.0\n", "bogus_key"),
    "negative_h_rms": ('preset = "default"\nh_rms = -1.0\n', "h_rms"),
    "string_h_rms": ('h_rms = "one micron"\n', "h_rms"),
    "bad_preset": ('preset = "no-such-preset"\n', "no-such-preset"),
    "bad_placement": ('placement = "sideways"\n', "placement"),
}


@pytest.mark.parametrize("which", sorted(TOML_CASES))
def test_bad_toml_exit_2(tmp_path, capsys, which):
    text, needle = TOML_CASES[which]
    path = tmp_path / f"{which}.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert cli.main(["tables", str(path), "--out", str(out)]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert needle in line
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["tables", "no-such-preset"], "no-such-preset"),
        (["tables", "missing-file.toml"], "missing-file.toml"),
        (["stribeck", "no-such-preset"], "no-such-preset"),
        (["stribeck", "default", "--compare", "no-such-preset"], "no-such-preset"),
        (["stribeck", "default", "--speeds", "1:2"], "--speeds"),
        (["stribeck", "default", "--speeds", "10:1:5"], "--speeds"),
        (["stribeck", "default", "--speeds", "1:1:5"], "--speeds"),
        (["stribeck", "default", "--speeds", "1e-3:1:1"], "--speeds"),
        (["stribeck", "default", "--speeds", "0:1:5"], "--speeds"),
        (["stribeck", "default", "--speeds", "-1:1:5"], "--speeds"),
        (["stribeck", "default", "--speeds", "a:b:5"], "--speeds"),
        (["stribeck", "default", "--speeds", "1e-3:1:2.5"], "--speeds"),
        (["stribeck", "default", "--cells", "2"], "--cells"),
        (["tables", "default", "--points", "1"], "--points"),
        (["tables", "default", "--points", "many"], "--points"),
    ],
)
def test_bad_arguments_exit_2(tmp_path, capsys, argv, needle):
    out = tmp_path / "out"
    assert cli.main([*argv, "--out", str(out)]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert needle in line
    assert not out.exists()


def test_parse_speeds():
    v = cli.parse_speeds("1e-7:10:60")
    assert v.shape == (60,) and math.isclose(v[0], 1e-7) and math.isclose(v[-1], 10.0)
    assert np.allclose(np.diff(np.log(v)), np.log(1e8) / 59)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [(["tables", "no-such-preset"], "no-such-preset"), (["stribeck", "default", "--speeds", "1:2"], "--speeds")],
)
def test_console_script_error_path(tmp_path, argv, needle):
    exe = _console_script()
    if exe is None:
        pytest.skip("ehl-jax console script not installed")
    out = tmp_path / "out"
    r = subprocess.run([exe, *argv, "--out", str(out)], check=False, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert needle in _one_error_line(r.stderr)
    assert r.stdout == ""
    assert not out.exists()


# -- stribeck -----------------------------------------------------------------------------------------------------
def test_stribeck_small_run(tmp_path):
    # 7 speeds on 80 cells: the same compiled steady march as the 7-speed curves of tests/test_transient.py (with
    # pytest-xdist the workers share compiled programs through the run's cache; any other size is a compile of
    # its own, 1-2 min on 2 cores)
    out = tmp_path / "st"
    assert cli.main(["stribeck", "default", "--speeds", "1e-3:1:7", "--cells", "80", "--out", str(out)]) == 0
    header, data = _read(out / "stribeck.csv")
    assert header == STRIBECK_HEADER
    assert data.shape == (7, 8)
    assert np.all(np.isfinite(data))
    assert np.allclose(data[:, 0], np.geomspace(1e-3, 1.0, 7))
    assert np.all(data[:, 1] > 0)  # mu
    assert np.allclose(data[:, 1], data[:, 2] + data[:, 3])  # mu = mu_contact + mu_fluid
    assert np.all(data[:, 6] > 0)  # min gap
    _assert_png(out / "stribeck.png")
    doc = json.loads((out / "case.json").read_text())
    assert doc["numerics"]["n_cells"] == 80
    assert doc["case"]["name"] == "default"
    assert len(doc["speeds"]["values_m_s"]) == 7


def test_stribeck_compare_files(tmp_path, monkeypatch):
    monkeypatch.setattr(cli.stribeck, "_solve_stribeck", _fake_result)
    toml = tmp_path / "my case.toml"
    toml.write_text('preset = "default"\nh_rms = 2e-6\n')
    out = tmp_path / "cmp"
    argv = ["stribeck", "default", "--speeds", "1e-3:1:5", "--compare", "seed-3um", str(toml), "default",
            "--out", str(out)]
    assert cli.main(argv) == 0
    names = {"stribeck.csv", "stribeck_seed-3um.csv", "stribeck_my_case.csv", "stribeck_default.csv"}
    assert names <= {p.name for p in out.iterdir()}
    for name in names:
        header, data = _read(out / name)
        assert header == STRIBECK_HEADER and data.shape == (5, 8)
    _, d3 = _read(out / "stribeck_seed-3um.csv")
    assert math.isclose(d3[0, 6], 0.5 * 3e-6)  # the compared case's own result
    _assert_png(out / "stribeck.png")
    doc = json.loads((out / "case.json").read_text())
    assert [c["name"] for c in doc["compare"]] == ["seed-3um", "my case", "default"]
    assert doc["compare"][1]["h_rms"] == 2e-6


def test_convergence_error_exit_3_and_no_csv(tmp_path, capsys, monkeypatch):
    from ehl_jax.solvers import steady

    def failing(case, speeds, numerics=None, **kw):
        raise ConvergenceError(f"steady solve did not converge at speed v = 0.1 m/s (case {case.name!r}): bad",
                               speed=0.1)

    monkeypatch.setattr(steady, "stribeck", failing)
    out = tmp_path / "st"
    assert cli.main(["stribeck", "default", "--speeds", "1e-3:1:4", "--out", str(out)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("ehl-jax: error: ") and "v = 0.1 m/s" in err[-1]
    assert "(case 'default')" in err[-1]  # the real case name, not the neutral one the solver saw
    assert not out.exists() or not list(out.iterdir())


def test_non_finite_result_is_a_convergence_error(tmp_path, capsys, monkeypatch):
    def nan_mu(case, speeds, numerics):
        r = _fake_result(case, speeds, numerics)
        r.mu[2] = np.nan
        return r

    monkeypatch.setattr(cli.stribeck, "_solve_stribeck", nan_mu)
    out = tmp_path / "st"
    out.mkdir()
    (out / "case.json").write_text("{}")  # an earlier complete run stays as it was
    assert cli.main(["-q", "stribeck", "default", "--speeds", "1e-3:1:4", "--out", str(out)]) == 3
    assert "non-finite mu" in _one_error_line(capsys.readouterr().err)
    assert {p.name for p in out.iterdir()} == {"case.json"}


# -- io -----------------------------------------------------------------------------------------------------------
def test_write_csv_exact_and_atomic(tmp_path):
    p = tmp_path / "a.csv"
    io.write_csv(p, ["x", "y"], {"x": [1.0, 2.0], "y": [1 / 3, 1e-300]})
    assert p.read_text() == "x,y\n1,0.3333333333\n2,1e-300\n"
    with pytest.raises(ValueError, match="different lengths"):
        io.write_csv(p, ["x", "y"], {"x": [1.0], "y": [1.0, 2.0]})
    with pytest.raises(ValueError, match="missing columns"):
        io.write_csv(p, ["x", "y"], {"x": [1.0]})
    with pytest.raises(RuntimeError), io.atomic_path(p) as tmp:
        tmp.write_text("partial")
        raise RuntimeError("crash while writing")
    assert p.read_text() == "x,y\n1,0.3333333333\n2,1e-300\n"  # untouched
    assert [q.name for q in tmp_path.iterdir()] == ["a.csv"]  # no temporary file left


# -- demo ---------------------------------------------------------------------------------------------------------
def test_demo_files(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli.stribeck, "_solve_stribeck", _fake_result)
    out = tmp_path / "out"
    # the tables and Stribeck steps (the transient step calls the CLI transient functions that tests/test_transient.py
    # runs; the demo step itself is not run here: a two-period Fig. 9 run costs a minute)
    assert demo.main(["--out", str(out), "--speeds", "1e-7:10:6", "--steps", "tables,stribeck"]) == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"tables.csv", "tables.png", "stribeck.csv", "stribeck_seed-3um.csv", "stribeck.png",
                     "case.json"}
    assert _read(out / "stribeck.csv")[0] == STRIBECK_HEADER
    assert _read(out / "tables.csv")[0] == TABLE_HEADER
    doc = json.loads((out / "case.json").read_text())
    assert doc["case"]["name"] == "default" and doc["compare"][0]["h_rms"] == 3e-6
    assert doc["demo"]["steps"] == ["tables", "stribeck"]
    assert str(out / "stribeck.png") in capsys.readouterr().out  # says where the files are


def test_demo_bad_step(tmp_path, capsys):
    assert demo.main(["--out", str(tmp_path / "o"), "--steps", "tables,nope"]) == 2
    assert "--steps" in capsys.readouterr().err
    assert demo.main(["--bogus"]) == 2
    assert "--bogus" in _one_error_line(capsys.readouterr().err.replace("ehl-jax demo:", "ehl-jax:"))


def test_figures_are_drawn_without_mathtext(tmp_path, monkeypatch):
    """The figures write plain text (log ticks 10⁻², 2×10⁻³): the mathtext parser costs ~10 ms a label, half a
    second of a figure. A parse attempt fails this test; the log-tick labels read back as the numbers they mark."""
    import matplotlib.mathtext

    from ehl_jax.plotting import _PlainLogFormatter, plot_stribeck, plot_tables

    def no_mathtext(*a, **k):
        raise AssertionError("mathtext parsed")

    monkeypatch.setattr(matplotlib.mathtext.MathTextParser, "parse", no_mathtext)
    s = np.geomspace(0.05, 20.0, 50)
    rows = {"gap_over_hrms": s, "p_cont_Pa": 1e6 * np.exp(-s), "contact_area_ratio": 0.3 * np.exp(-s)}
    rows.update({k: np.linspace(0.01, 1.0, s.size) for k in ("phi_p", "phi_s", "phi_f", "phi_fs", "phi_fp")})
    _assert_png(plot_tables(rows, tmp_path / "t.png", e_star=1e7, title="case 'x'"))
    case = Case.preset("default")
    res = _fake_result(case, np.geomspace(1e-4, 1.0, 12), None)
    _assert_png(plot_stribeck([("default", res)], tmp_path / "s.png"))
    f = _PlainLogFormatter()
    assert [f._num_to_string(x, 1e-3, 1e3) for x in (0.01, 1.0, 100.0, 2e-3)] == ["10⁻²", "10⁰", "10²", "2×10⁻³"]


@pytest.mark.parametrize("preset", [None, "2"])
def test_the_program_loads_scipys_blas_with_one_thread_unless_the_user_set_it(preset):
    """``main()`` run as the program (no argv) sets OPENBLAS_NUM_THREADS=1 before scipy loads its OpenBLAS (the
    LAPACK behind jax's CPU LU), so the solvers need no threadpoolctl scan; a user's own value is kept."""
    import os

    code = ("import sys; sys.argv = ['ehl-jax', 'presets']; from ehl_jax import cli; cli.main(); "
            "import scipy.linalg; from threadpoolctl import threadpool_info; "
            "import os; print(os.environ['OPENBLAS_NUM_THREADS'], "
            "[i['num_threads'] for i in threadpool_info() if 'libscipy_openblas-' in i['filepath']])")
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if preset is not None:
        env["OPENBLAS_NUM_THREADS"] = preset
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120,
                         check=True).stdout.strip().splitlines()[-1]
    value, threads = out.split(" ", 1)
    assert value == (preset or "1")
    assert set(json.loads(threads)) <= {int(preset or 1)}  # scipy's own OpenBLAS (none on other BLAS builds)
