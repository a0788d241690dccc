"""Named parameter sets: every parameter set of the seed paper (spec §10).

Where the seed omits a value, the preset says what was assumed.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Preset:
    """A named case: the full ``description`` (sources and assumptions), the Case ``fields`` and a short ``title``
    for listings."""

    description: str
    fields: dict = field(default_factory=dict)
    title: str = ""


_SEED3 = dict(
    radius=4e-3, load=100.0, youngs_modulus=3e6, poisson_ratio=0.5, viscosity=0.1, tau_contact=1e6,
    h_rms=1e-6, hurst=0.8, q0=1e4, qr=3e5, q1=3e9, gamma=0.42, cutoff_gap=1e-9,
)
_IFAS = dict(
    _SEED3, radius=2.5e-3, load=777.5, h_rms=2.4e-6, q0=311.0, qr=311.0, q1=5.9e7, tau_contact=10e6,
)
_IFAS_NOTE = (
    " Spectrum as printed in the seed's Fig. 10 caption (q0 = qr = 311 1/m, q1 = 5.9e7 1/m, H = 0.8, h_rms = 2.4 um);"
    " the printed q0 is suspect (lambda0 = 2 cm >> contact width; rms slope only 0.017, so the contact centre is in"
    " full contact) - kept as printed, see spec §12 item 4."
)
#: ALTERNATIVE spectrum for Fig. 12 (not the seed's printed one): the seed §3 spectral shape at h_rms = 2.4 um
_IFAS_ALT = dict(_IFAS, q0=1e4, qr=3e5, q1=3e9)
_IFAS_ALT_NOTE = (
    " with an ALTERNATIVE spectrum, not the printed one: the seed §3 spectral shape (q0 = 1e4, qr = 3e5, q1 = 3e9 1/m,"
    " H = 0.8, as in 'default') scaled to the printed h_rms = 2.4 um (rms slope 6.7) in place of the printed"
    " q0 = qr = 311, q1 = 5.9e7 1/m (rms slope 0.017: percolated centre, boundary mu ~ 20 at 10 MPa, no thin films"
    " to shear). Chosen because it gives a plausible boundary mu (~0.6 at 10 MPa) and lambda0 = 0.63 mm < contact"
    " width; every other value as printed. See docs/design_decisions.md, 'Fig. 12: the sigma_f = 1 MPa peak'."
)

#: seed §4.1, Vladescu et al.'s rig: steel cylinder on fused silica, E* = 1/((1 − ν1²)/E1 + (1 − ν2²)/E2) = 56.6 GPa
#: from (210 GPa, 0.29) and (73 GPa, 0.17), entered as E with ν = 0
_STEEL_SILICA = dict(
    _SEED3, radius=4e-2, load=1000.0, youngs_modulus=56.6e9, poisson_ratio=0.0, viscosity=0.062,
    tau_contact=10e6, h_rms=18e-9, hurst=0.8, q0=1e5, qr=1e5, q1=1e9,
)
#: seed §4.2, the IFAS rig: NBR o-ring segment (D = 5 mm, L = 4 cm) on a rotating steel cylinder (R = 20 cm)
_IFAS_RIG = dict(
    _SEED3, radius=1.0 / (1.0 / 2.5e-3 + 1.0 / 0.2), load=31.0 / 0.04, h_rms=2e-6, tau_contact=11.5e6,
)
_IFAS_RIG_NOTE = (
    " Seed §4.2, IFAS rig: NBR o-ring segment D = 5 mm, L = 4 cm on a steel cylinder R = 20 cm (effective radius"
    " 1/(1/2.5 mm + 1/20 cm) = 2.47 mm), sandblasted steel h_rms = 2 um, eta = 0.1 Pa s, sigma_f = 11.5 MPa (Fig. 18"
    " caption). ASSUMED (not in the seed's text): E = 3 MPa, nu = 0.5 for the NBR (as the seed's IFAS simulations,"
    " Figs. 10-12) and the seed §3 spectral shape (H = 0.8, q0 = 1e4, qr = 3e5, q1 = 3e9 1/m) scaled to 2 um."
)

PRESETS: dict[str, Preset] = {
    "default": Preset(
        "Seed §3 cylinder: R = 4 mm, E = 3 MPa, nu = 0.5, w = 100 N/m, eta = 0.1 Pa s, tau1 = 1 MPa, h_rms = 1 um,"
        " H = 0.8, qr = 3e5 1/m; q0 = 1e4 and q1 = 3e9 1/m assumed (not stated in the seed).",
        dict(_SEED3),
        title="seed §3 soft cylinder, h_rms 1 um",
    ),
    "seed-3um": Preset(
        "Seed §3 cylinder with the rougher surface, h_rms = 3 um (same spectral shape; q0 = 1e4, q1 = 3e9 1/m assumed).",
        dict(_SEED3, h_rms=3e-6),
        title="seed §3 cylinder, rougher (h_rms 3 um)",
    ),
    "ifas-R2.5mm-sf10": Preset(
        "Seed Figs. 10, 12a: R = 2.5 mm, w = 777.5 N/m, sigma_f = 10 MPa." + _IFAS_NOTE, dict(_IFAS),
        title="IFAS rig, Figs. 10, 12a (printed spectrum)",
    ),
    "ifas-R2.5mm-sf1": Preset(
        "Seed Fig. 12c: R = 2.5 mm, w = 777.5 N/m, sigma_f = 1 MPa." + _IFAS_NOTE, dict(_IFAS, tau_contact=1e6),
        title="IFAS rig, Fig. 12c (printed spectrum)",
    ),
    "ifas-R2.5cm-sf10": Preset(
        "Seed Figs. 11, 12b: R = 2.5 cm, w = 777.5 N/m, sigma_f = 10 MPa." + _IFAS_NOTE, dict(_IFAS, radius=2.5e-2),
        title="IFAS rig, Figs. 11, 12b (printed spectrum)",
    ),
    "ifas-R2.5cm-sf1": Preset(
        "Seed Fig. 12d: R = 2.5 cm, w = 777.5 N/m, sigma_f = 1 MPa." + _IFAS_NOTE,
        dict(_IFAS, radius=2.5e-2, tau_contact=1e6),
        title="IFAS rig, Fig. 12d (printed spectrum)",
    ),
    # Seed Fig. 12 with an alternative, clearly labelled spectrum (docs/design_decisions.md, "Fig. 12: the sigma_f = 1 MPa
    # peak"): the printed-spectrum presets above cannot show the seed's peak (percolated centre, no thin films).
    "ifas-alt-R2.5mm-sf10": Preset(
        "Seed Fig. 12a (R = 2.5 mm, w = 777.5 N/m, sigma_f = 10 MPa)" + _IFAS_ALT_NOTE, dict(_IFAS_ALT),
        title="IFAS rig, Fig. 12a, alternative spectrum",
    ),
    "ifas-alt-R2.5mm-sf1": Preset(
        "Seed Fig. 12c (R = 2.5 mm, w = 777.5 N/m, sigma_f = 1 MPa)" + _IFAS_ALT_NOTE,
        dict(_IFAS_ALT, tau_contact=1e6),
        title="IFAS rig, Fig. 12c, alternative spectrum",
    ),
    "ifas-alt-R2.5cm-sf10": Preset(
        "Seed Fig. 12b (R = 2.5 cm, w = 777.5 N/m, sigma_f = 10 MPa)" + _IFAS_ALT_NOTE,
        dict(_IFAS_ALT, radius=2.5e-2),
        title="IFAS rig, Fig. 12b, alternative spectrum",
    ),
    "ifas-alt-R2.5cm-sf1": Preset(
        "Seed Fig. 12d (R = 2.5 cm, w = 777.5 N/m, sigma_f = 1 MPa)" + _IFAS_ALT_NOTE,
        dict(_IFAS_ALT, radius=2.5e-2, tau_contact=1e6),
        title="IFAS rig, Fig. 12d, alternative spectrum",
    ),
    "fzj": Preset(
        "Seed Fig. 16 ('fzj'): R = 1 mm, E* = 3.95 MPa (E = 2.9625 MPa, nu = 0.5), w = 117 N/m, eta = 0.1 Pa s,"
        " sigma_f = 1 MPa, h_rms = 1 um, H = 1 (D_f = 2), q0 = 1e4, qr = 3e5, q1 = 3e9 1/m.",
        dict(_SEED3, radius=1e-3, youngs_modulus=3.95e6 * 0.75, load=117.0, hurst=1.0),
        title="FZJ rig, Fig. 16",
    ),
    "steel-silica": Preset(
        "Seed §4.1 reciprocating rig (Vladescu et al.): steel ball-like cylinder R = 4 cm on fused silica, w = 1000 N/m,"
        " oil eta = 0.062 Pa s (45 C), steel h_rms = 18 nm. Stiff and lightly loaded (nearly rigid): E* = 56.6 GPa"
        " entered as E with nu = 0. Spectrum shape not given: H = 0.8, q0 = qr = 1e5, q1 = 1e9 1/m assumed;"
        " tau1 = 10 MPa assumed.",
        dict(_STEEL_SILICA),
        title="steel on fused silica, seed §4.1 (stiff)",
    ),
    "ifas-rig-31N": Preset(
        "F_N = 31 N (w = 775 N/m), roughness on the moving steel cylinder (the experiment; the seed's solid"
        " curves)." + _IFAS_RIG_NOTE, dict(_IFAS_RIG, placement="moving"),
        title="IFAS rig §4.2, 31 N, rough moving surface",
    ),
    "ifas-rig-31N-fixed": Preset(
        "F_N = 31 N (w = 775 N/m), roughness on the fixed o-ring (the seed's dashed curves, its §2 theory)."
        + _IFAS_RIG_NOTE, dict(_IFAS_RIG), title="IFAS rig §4.2, 31 N, rough fixed surface",
    ),
    "ifas-rig-62N": Preset(
        "F_N = 62 N (w = 1550 N/m), roughness on the moving steel cylinder." + _IFAS_RIG_NOTE,
        dict(_IFAS_RIG, load=62.0 / 0.04, placement="moving"), title="IFAS rig §4.2, 62 N, rough moving surface",
    ),
    "ifas-rig-62N-fixed": Preset(
        "F_N = 62 N (w = 1550 N/m), roughness on the fixed o-ring." + _IFAS_RIG_NOTE,
        dict(_IFAS_RIG, load=62.0 / 0.04), title="IFAS rig §4.2, 62 N, rough fixed surface",
    ),
    "steel-silica-3000": Preset(
        "Seed §4.1 reciprocating rig (Vladescu et al.) at w = 3000 N/m (seed Fig. 14, green); otherwise as"
        " steel-silica (E* = 56.6 GPa from E = 210/73 GPa, nu = 0.29/0.17; eta = 0.062 Pa s; h_rms = 18 nm; spectrum"
        " shape and tau1 = 10 MPa assumed).",
        dict(_STEEL_SILICA, load=3000.0),
        title="steel on fused silica at 3000 N/m, seed §4.1",
    ),
}


def describe() -> list[tuple[str, str]]:
    """(name, full description) of every preset."""
    return [(k, v.description) for k, v in PRESETS.items()]
