"""Transient runs of the seed's figures (spec §10.2, §10.3): each names a case preset, the kinematics and t_end.

``ehl-jax transient fig9-sinus-1um --out DIR`` runs one; :func:`get` returns a :class:`TransientPreset`.
Where the seed leaves a value open, the description says what was assumed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import ParameterError
from .kinematics import AccelDecel, Kinematics, MultiRamp, Sinus


@dataclass(frozen=True)
class TransientPreset:
    """A case preset + kinematics + end time (s), with the time window the seed's figure shows (``window``) and a
    one-line description."""

    description: str
    case: str
    kinematics: Kinematics
    t_end: float
    window: tuple | None = None
    #: the curve under an accelerate–decelerate plot: "steady" (the Stribeck curve of ``ehl_jax.stribeck``; the
    #: CLI falls back to a quasi-steady run if it fails) or "quasi-steady" (a run at 1e-4 m/s² per m/s of v_max)
    overlay: str = "steady"
    #: a reciprocating run, plotted as the seed plots its rig data: μ and min gap against the stroke angle
    #: 360°·f·t of the last period (Sinus kinematics)
    stroke_angle: bool = False

    def load_case(self):
        from .case import Case

        return Case.preset(self.case)

    @property
    def stribeck_overlay(self) -> bool:
        """Accelerate–decelerate runs are plotted against log|v| over the steady Stribeck curve (Figs. 10–12)."""
        return isinstance(self.kinematics, AccelDecel)


def _ramp(t0: float) -> MultiRamp:
    """Seed Fig. 6b / 7 / 8: t1 − t0 = 2 s, t2 = t1 (a jump to rest), t3 − t2 = 10 s, v_max = 1 m/s."""
    t1 = t0 + 2.0
    return MultiRamp(v_max=1.0, t0=t0, t1=t1, t2=t1, t3=t1 + 10.0)


_RAMP_NOTE = (" MultiRamp t1 - t0 = 2 s, t2 = t1 (jump to rest), t3 - t2 = 10 s; v_max = 1 m/s assumed for Fig. 7"
              " (not stated); run from the rough-Hertz state through the whole history, window around t3.")
_SQUEEZE_NOTE = (" AccelDecel 0 -> 1 m/s -> 0 from the rough-Hertz state; plotted against log|v| over the steady"
                 " Stribeck curve (the seed's a = 0; on this percolated contact the steady solver needs its"
                 " pseudo-transient repair where the fluid floods the closed centre, ~3.5e-3 m/s for R = 2.5 mm on"
                 " 320 cells). The squeezed-in fluid invades the contact cell by cell: the plateau end converges"
                 " slowly with the grid (quasi-steady run, a = 1e-4: 0.041, 0.006 m/s on 80, 320 cells; a = 0.5:"
                 " 0.134, 0.085 m/s).")
_ALT_NOTE = (" AccelDecel 0 -> 1 m/s -> 0 from the rough-Hertz state, over the steady Stribeck curve. With this"
             " spectrum sigma_f = 1 MPa gives the seed's friction peak (thin-film shear, fluid dominated) where"
             " 10 MPa gives a plateau; see docs/design_decisions.md, 'Fig. 12: the sigma_f = 1 MPa peak'.")

PRESETS: dict[str, TransientPreset] = {
    "fig7-ramp-2ms": TransientPreset(
        "Seed Fig. 7 red: h_rms = 1 um, ramp time t0 = 2 ms." + _RAMP_NOTE, "default", _ramp(0.002), 12.002 + 0.3,
        window=(12.002 - 0.05, 12.002 + 0.3)),
    "fig7-ramp-50ms": TransientPreset(
        "Seed Fig. 7 green: h_rms = 1 um, ramp time t0 = 50 ms." + _RAMP_NOTE, "default", _ramp(0.05), 12.05 + 0.3,
        window=(12.05 - 0.05, 12.05 + 0.3)),
    "fig8-3um": TransientPreset(
        "Seed Fig. 8 red: h_rms = 3 um, ramp to 1 m/s in t0 = 0.1 s." + _RAMP_NOTE, "seed-3um", _ramp(0.1),
        12.1 + 0.5, window=(12.1 - 0.05, 12.1 + 0.5)),
    "fig8-1um": TransientPreset(
        "Seed Fig. 8 green: h_rms = 1 um, ramp to 1 m/s in t0 = 0.1 s." + _RAMP_NOTE, "default", _ramp(0.1),
        12.1 + 0.5, window=(12.1 - 0.05, 12.1 + 0.5)),
    "fig9-sinus-1um": TransientPreset(
        "Seed Fig. 9 green: h_rms = 1 um, v = 1 m/s sin(2 pi 1 Hz t), two periods from the rough-Hertz state.",
        "default", Sinus(amplitude=1.0, frequency=1.0), 2.0),
    "fig9-sinus-3um": TransientPreset(
        "Seed Fig. 9 red: h_rms = 3 um, v = 1 m/s sin(2 pi 1 Hz t), two periods from the rough-Hertz state.",
        "seed-3um", Sinus(amplitude=1.0, frequency=1.0), 2.0),
    "fig10-a0.02": TransientPreset(
        "Seed Fig. 10: IFAS R = 2.5 mm, sigma_f = 10 MPa, a = 0.02 m/s^2." + _SQUEEZE_NOTE, "ifas-R2.5mm-sf10",
        AccelDecel(0.02, 1.0), 100.0),
    "fig10-a0.1": TransientPreset(
        "Seed Fig. 10: IFAS R = 2.5 mm, sigma_f = 10 MPa, a = 0.1 m/s^2." + _SQUEEZE_NOTE, "ifas-R2.5mm-sf10",
        AccelDecel(0.1, 1.0), 20.0),
    "fig10-a0.5": TransientPreset(
        "Seed Fig. 10: IFAS R = 2.5 mm, sigma_f = 10 MPa, a = 0.5 m/s^2." + _SQUEEZE_NOTE, "ifas-R2.5mm-sf10",
        AccelDecel(0.5, 1.0), 4.0),
    "fig11-a0.02": TransientPreset(
        "Seed Fig. 11: IFAS R = 2.5 cm, sigma_f = 10 MPa, a = 0.02 m/s^2." + _SQUEEZE_NOTE, "ifas-R2.5cm-sf10",
        AccelDecel(0.02, 1.0), 100.0),
    "fig11-a0.1": TransientPreset(
        "Seed Fig. 11: IFAS R = 2.5 cm, sigma_f = 10 MPa, a = 0.1 m/s^2." + _SQUEEZE_NOTE, "ifas-R2.5cm-sf10",
        AccelDecel(0.1, 1.0), 20.0),
    "fig11-a0.5": TransientPreset(
        "Seed Fig. 11: IFAS R = 2.5 cm, sigma_f = 10 MPa, a = 0.5 m/s^2." + _SQUEEZE_NOTE, "ifas-R2.5cm-sf10",
        AccelDecel(0.5, 1.0), 4.0),
    "fig12-R2.5mm-sf10": TransientPreset(
        "Seed Fig. 12a: R = 2.5 mm, sigma_f = 10 MPa, a = 0.1 m/s^2 (the seed overlays all accelerations; 0.1 chosen)."
        + _SQUEEZE_NOTE, "ifas-R2.5mm-sf10", AccelDecel(0.1, 1.0), 20.0),
    "fig12-R2.5cm-sf10": TransientPreset(
        "Seed Fig. 12b: R = 2.5 cm, sigma_f = 10 MPa, a = 0.1 m/s^2 (0.1 chosen)." + _SQUEEZE_NOTE,
        "ifas-R2.5cm-sf10", AccelDecel(0.1, 1.0), 20.0),
    "fig12-R2.5mm-sf1": TransientPreset(
        "Seed Fig. 12c: R = 2.5 mm, sigma_f = 1 MPa, a = 0.1 m/s^2 (0.1 chosen). The seed finds a friction peak"
        " replacing the plateau; not reproduced with the printed spectrum (percolated centre: no thin films to shear)."
        + _SQUEEZE_NOTE, "ifas-R2.5mm-sf1", AccelDecel(0.1, 1.0), 20.0),
    "fig12-R2.5cm-sf1": TransientPreset(
        "Seed Fig. 12d: R = 2.5 cm, sigma_f = 1 MPa, a = 0.1 m/s^2 (0.1 chosen)." + _SQUEEZE_NOTE,
        "ifas-R2.5cm-sf1", AccelDecel(0.1, 1.0), 20.0),
    "fig12alt-R2.5mm-sf10": TransientPreset(
        "Seed Fig. 12a with the ALTERNATIVE spectrum of preset ifas-alt-R2.5mm-sf10 (seed §3 shape at h_rms = 2.4 um"
        " instead of the printed q0 = 311 1/m): R = 2.5 mm, sigma_f = 10 MPa, a = 0.1 m/s^2." + _ALT_NOTE,
        "ifas-alt-R2.5mm-sf10", AccelDecel(0.1, 1.0), 20.0),
    "fig12alt-R2.5cm-sf10": TransientPreset(
        "Seed Fig. 12b with the ALTERNATIVE spectrum of preset ifas-alt-R2.5cm-sf10: R = 2.5 cm, sigma_f = 10 MPa,"
        " a = 0.1 m/s^2." + _ALT_NOTE, "ifas-alt-R2.5cm-sf10", AccelDecel(0.1, 1.0), 20.0),
    "fig12alt-R2.5mm-sf1": TransientPreset(
        "Seed Fig. 12c with the ALTERNATIVE spectrum of preset ifas-alt-R2.5mm-sf1: R = 2.5 mm, sigma_f = 1 MPa,"
        " a = 0.1 m/s^2." + _ALT_NOTE, "ifas-alt-R2.5mm-sf1", AccelDecel(0.1, 1.0), 20.0),
    "fig12alt-R2.5cm-sf1": TransientPreset(
        "Seed Fig. 12d with the ALTERNATIVE spectrum of preset ifas-alt-R2.5cm-sf1: R = 2.5 cm, sigma_f = 1 MPa,"
        " a = 0.1 m/s^2." + _ALT_NOTE, "ifas-alt-R2.5cm-sf1", AccelDecel(0.1, 1.0), 20.0),
    "vladescu-2Hz": TransientPreset(
        "Seed Figs. 13 (red), §4.1: Vladescu et al.'s reciprocating rig, steel cylinder R = 4 cm on fused silica,"
        " w = 1000 N/m, stroke d = 2.86 cm at f = 2 Hz: x = (d/2) sin(2 pi f t), v = pi f d sin(2 pi f t)"
        " (V = 0.180 m/s; stroke angle 360 f t, reversal at 180 deg; spec §10.3); two periods from the"
        " rough-Hertz state, the second one plotted against the stroke angle. The seed compares with the"
        " experiment only qualitatively (the rig's 2 mm ring is not a Hertzian cylinder).", "steel-silica",
        Sinus(amplitude=math.pi * 2.0 * 0.0286, frequency=2.0), 1.0, stroke_angle=True),
    "vladescu-3Hz": TransientPreset(
        "Seed Figs. 13 (green) and 14 (red), §4.1: as vladescu-2Hz at f = 3 Hz (V = 0.270 m/s), w = 1000 N/m;"
        " two periods.", "steel-silica", Sinus(amplitude=math.pi * 3.0 * 0.0286, frequency=3.0), 2.0 / 3.0,
        stroke_angle=True),
    "vladescu-3Hz-3000Nm": TransientPreset(
        "Seed Fig. 14 (green), §4.1: as vladescu-3Hz at w = 3000 N/m (preset steel-silica-3000); two periods.",
        "steel-silica-3000", Sinus(amplitude=math.pi * 3.0 * 0.0286, frequency=3.0), 2.0 / 3.0, stroke_angle=True),
    **{f"ifas-rig-{n}-v{v:g}{tag}": TransientPreset(
        f"Seed Fig. 18, §4.2: IFAS rig, F_N = {n[:-1]} N, accelerate 0 -> {v:g} m/s -> 0 at a = 0.1 m/s^2 (ASSUMED: the"
        " seed gives neither the three maximum speeds nor the acceleration), roughness on the "
        + ("fixed o-ring (the seed's dashed curves)." if tag else "moving steel cylinder (the seed's solid curves).")
        + " From the rough-Hertz state; mu and v against time.", f"ifas-rig-{n}{tag}", AccelDecel(0.1, v),
        2.0 * v / 0.1)
        for n, speeds in (("31N", (0.05, 0.1, 0.2)), ("62N", (0.1,))) for v in speeds for tag in ("", "-fixed")},
    "fig16-fzj": TransientPreset(
        "Seed Fig. 16 ('fzj'): R = 1 mm, E* = 3.95 MPa, w = 117 N/m, sigma_f = 1 MPa, H = 1; alternating sinus with"
        " stroke d = 0.1 m in T = 0.1 s read as half a sine period: f = 5 Hz, V = pi d/(2T) = 1.571 m/s (spec §10.3,"
        " interpretation); two periods.", "fzj", Sinus(amplitude=3.141592653589793 * 0.1 / 0.2, frequency=5.0), 0.4),
}


def get(name: str) -> TransientPreset:
    if name not in PRESETS:
        raise ParameterError("transient preset", name, "", f"one of {', '.join(PRESETS)}")
    return PRESETS[name]


def describe() -> list[tuple[str, str]]:
    return [(k, v.description) for k, v in PRESETS.items()]
