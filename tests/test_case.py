"""Case, presets, TOML/PSD input: validation errors name parameter, value, unit and range."""

import math

import jax
import numpy as np
import pytest

from ehl_jax import PRESETS, Case, InputFileError, ParameterError
from ehl_jax.case import FIELDS
from ehl_jax.roughness import SelfAffine, Tabulated, load_psd_csv


def test_default_preset_is_seed_section3():
    c = Case.preset("default")
    assert (c.radius, c.load, c.youngs_modulus, c.poisson_ratio) == (4e-3, 100.0, 3e6, 0.5)
    assert (c.viscosity, c.tau_contact, c.h_rms, c.hurst) == (0.1, 1e6, 1e-6, 0.8)
    assert (c.q0, c.qr, c.q1, c.gamma, c.cutoff_gap) == (1e4, 3e5, 3e9, 0.42, 1e-9)
    assert c.placement == "stationary" and c.flow_model == "persson"
    # Hertz numbers of spec §11 (E* = 4 MPa)
    assert c.e_star == pytest.approx(4e6)
    assert c.hertz_half_width == pytest.approx(0.357e-3, rel=2e-3)
    assert c.hertz_pressure == pytest.approx(0.178e6, rel=3e-3)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_builds(name):
    c = Case.preset(name)
    assert c.name == name
    s = c.spectrum()
    assert s.h_rms == pytest.approx(c.h_rms, rel=1e-12)


def test_spectrum_conventions_closed_forms():
    s = Case.preset("default").spectrum()
    # h_rms² = 2π∫qC dq reproduces the h_rms the C0 closed form was built from; rms slope of spec §11
    assert s.h_rms_from_C() == pytest.approx(1e-6, rel=1e-12)
    assert s.rms_slope == pytest.approx(2.79, rel=2e-3)
    assert Case.preset("seed-3um").spectrum().rms_slope == pytest.approx(8.37, rel=2e-3)
    # no roll-off form of the spec: C0 q0^{2(1+H)} = H h²/(π(q0^{-2H} - q1^{-2H}))
    n = SelfAffine(1e-6, 0.8, 1e4, 1e4, 3e9)
    H = 0.8
    assert n.C0 * 1e4 ** (2 * (1 + H)) == pytest.approx(H * 1e-12 / (math.pi * (1e4 ** (-2 * H) - 3e9 ** (-2 * H))))
    # tabulated copy has the same moments (power-law segments are integrated exactly)
    t = s.tabulate(300)
    assert t.h_rms == pytest.approx(1e-6, rel=1e-6)
    assert t.rms_slope == pytest.approx(s.rms_slope, rel=1e-6)
    # λ² C scales h_rms by λ
    assert t.scaled(3.0).h_rms == pytest.approx(3e-6, rel=1e-6)


@pytest.mark.parametrize(
    "field, value, unit",
    [
        ("h_rms", 0.0, "m"), ("h_rms", -1e-6, "m"), ("hurst", 0.0, "-"), ("hurst", 1.2, "-"),
        ("youngs_modulus", -3e6, "Pa"), ("poisson_ratio", 0.6, "-"), ("poisson_ratio", -1.0, "-"),
        ("viscosity", -0.1, "Pa s"), ("radius", 0.0, "m"), ("load", -5.0, "N/m"), ("tau_contact", -1.0, "Pa"),
        ("cutoff_gap", 0.0, "m"), ("gamma", 1.5, "-"),
    ],
)
def test_bad_field_names_parameter_value_unit_range(field, value, unit):
    with pytest.raises(ParameterError) as e:
        Case.preset("default").replace(**{field: value})
    msg = str(e.value)
    assert field in msg and repr(value) in msg and "valid range" in msg
    if unit != "-":
        assert unit in msg


def test_wavenumber_order():
    c = Case.preset("default")
    with pytest.raises(ParameterError, match="q0"):
        c.replace(q0=4e5)  # q0 > qr
    with pytest.raises(ParameterError, match="qr"):
        c.replace(qr=3e9)  # qr = q1
    assert c.replace(qr=1e4).qr == c.q0  # qr = q0: no roll-off, valid


def test_bad_static_choices_and_unknown_preset():
    with pytest.raises(ParameterError, match="placement"):
        Case.preset("default").replace(placement="sideways")
    with pytest.raises(ParameterError, match="flow_model"):
        Case.preset("default").replace(flow_model="magic")
    with pytest.raises(ParameterError, match="preset"):
        Case.preset("nosuch")


def test_toml(tmp_path):
    f = tmp_path / "my.toml"
    f.write_text('preset = "seed-3um"\nviscosity = 0.2\nplacement = "moving"\n')
    c = Case.from_toml(f)
    assert c.h_rms == 3e-6 and c.viscosity == 0.2 and c.placement == "moving" and c.name == "my"
    f.write_text("viscosity = 0.2\nbogus = 1\n")
    with pytest.raises(InputFileError, match="bogus") as e:
        Case.from_toml(f)
    assert "viscosity" in str(e.value)  # lists the valid keys
    f.write_text("viscosity = = 0.2\n")
    with pytest.raises(InputFileError, match="malformed TOML"):
        Case.from_toml(f)
    f.write_text('h_rms = "big"\n')
    with pytest.raises(ParameterError, match="h_rms"):
        Case.from_toml(f)
    f.write_text("h_rms = -1.0\n")
    with pytest.raises(ParameterError, match="h_rms"):
        Case.from_toml(f)


def test_psd_csv(tmp_path):
    s = Case.preset("default").spectrum().tabulate(200)
    f = tmp_path / "psd.csv"
    f.write_text("q [1/m], C [m^4]\n" + "\n".join(f"{float(q)!r},{float(C)!r}" for q, C in zip(s.q, s.C_values)))
    t = load_psd_csv(f)
    assert t.h_rms == pytest.approx(1e-6, rel=1e-6)
    case = Case.preset("default").with_psd(t)
    assert case.h_rms == pytest.approx(1e-6, rel=1e-6)
    toml = tmp_path / "c.toml"
    toml.write_text('psd_file = "psd.csv"\nh_rms = 2e-6\n')
    c2 = Case.from_toml(toml)
    assert c2.psd is not None and c2.spectrum().h_rms == pytest.approx(2e-6, rel=1e-9)
    f.write_text("q,C\n1e4,1e-20\nabc,2e-20\n")
    with pytest.raises(InputFileError, match=r"psd.csv:3: column 1"):
        load_psd_csv(f)
    f.write_text("q,C\n1e4,1e-20\n2e4,2e-20\n3e4,2e-20\n2.5e4,2e-20\n5e4,2e-20\n")
    with pytest.raises(InputFileError, match="increasing"):
        load_psd_csv(f)
    with pytest.raises(ParameterError, match="psd C"):
        Tabulated(np.array([1.0, 2.0]), np.array([1.0, -1.0]))


def test_case_is_a_pytree_of_differentiable_leaves():
    c = Case.preset("default")
    leaves = jax.tree_util.tree_leaves(c)
    assert len(leaves) == len(FIELDS) == 24  # every numeric field, and nothing static
    g = jax.grad(lambda c: c.e_star * c.h_rms)(c)
    assert g.youngs_modulus == pytest.approx(c.h_rms / (1 - 0.25))
    assert g.h_rms == pytest.approx(c.e_star)
