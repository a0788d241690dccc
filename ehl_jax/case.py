"""`Case`: one parameter set of the rough soft line contact, in SI units, as an immutable pytree.

Numeric fields are differentiable leaves (``jax.grad`` with respect to a Case gives a Case of gradients);
``placement``, ``flow_model``, ``name`` and an optional tabulated spectrum shape are static.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import numpy as np

from . import _config  # noqa: F401
from .errors import InputFileError, ParameterError, check_positive, check_range
from .rheology import PIEZOVISCOSITIES, RHEOLOGIES
from .roughness.spectrum import SelfAffine, Tabulated, validate_self_affine

#: numeric fields, their SI unit and meaning (also the valid TOML keys)
FIELDS: dict[str, tuple[str, str]] = {
    "radius": ("m", "cylinder radius R"),
    "load": ("N/m", "normal load per unit length w = F_N/L"),
    "youngs_modulus": ("Pa", "Young's modulus E of the cylinder"),
    "poisson_ratio": ("-", "Poisson ratio ν of the cylinder"),
    "viscosity": ("Pa s", "viscosity η0 at low shear and ambient pressure (the Newtonian viscosity)"),
    "tau_contact": ("Pa", "shear stress τ1 (σ_f) in the real contact area"),
    "h_rms": ("m", "rms roughness"),
    "hurst": ("-", "Hurst exponent H = 3 − D_f"),
    "q0": ("rad/m", "low cut-off wavenumber"),
    "qr": ("rad/m", "roll-off wavenumber (qr = q0: no roll-off)"),
    "q1": ("rad/m", "high cut-off wavenumber"),
    "gamma": ("-", "Yang–Persson elastic-energy correction γ"),
    "cutoff_gap": ("m", "gap cut-off u_c of the friction factor φ_f"),
    "viscosity_inf": ("Pa s", "infinite-shear viscosity η∞ (carreau-yasuda, cross)"),
    "relaxation_time": ("s", "time constant λ of the shear thinning, onset at γ̇ = 1/λ (carreau-yasuda, cross, power-law)"),
    "flow_index": ("-", "flow index n: η ∝ γ̇^(n−1) at high shear (carreau-yasuda, cross, power-law)"),
    "yasuda_a": ("-", "Yasuda transition exponent a; 2 is Carreau (carreau-yasuda)"),
    "eyring_stress": ("Pa", "Eyring stress τ0 (eyring)"),
    "pressure_viscosity": ("1/Pa", "pressure–viscosity coefficient α (barus)"),
    "roelands_z": ("-", "pressure index z (roelands)"),
    "roelands_p_ref": ("Pa", "reference pressure p_r (roelands)"),
    "drive_stiffness": ("N/m^2", "stiffness k of the drive spring per unit contact length, k_total/L (drive 'spring')"),
    "drive_mass": ("kg/m", "moving mass m per unit contact length, m_total/L (drive 'spring'; 0: massless)"),
    "creep_speed": ("m/s", "regularisation speed v_c of the contact friction's direction v/(v² + v_c²)^½ "
                           "(drive 'spring')"),
}
STATIC_FIELDS: dict[str, tuple[tuple[str, ...], str]] = {
    "placement": (("stationary", "moving"), "which surface carries the roughness"),
    "flow_model": (("persson", "patir-cheng"), "flow/friction-factor model"),
    "rheology": (RHEOLOGIES, "shear dependence of the viscosity (ehl_jax.rheology)"),
    "piezoviscosity": (PIEZOVISCOSITIES, "pressure dependence of the viscosity (ehl_jax.rheology)"),
    "drive": (("prescribed", "spring"), "how the sliding speed follows the kinematics: prescribed, or through a "
                                        "spring and mass (rig compliance, transient runs)"),
}
#: the fields that each rheology / pressure law uses (validated when it is chosen)
RHEOLOGY_FIELDS = {
    "newtonian": (), "carreau-yasuda": ("viscosity_inf", "relaxation_time", "flow_index", "yasuda_a"),
    "cross": ("viscosity_inf", "relaxation_time", "flow_index"), "power-law": ("relaxation_time", "flow_index"),
    "eyring": ("eyring_stress",), "none": (), "barus": ("pressure_viscosity",),
    "roelands": ("roelands_z", "roelands_p_ref"),
}
#: the fields that each drive uses
DRIVE_FIELDS = {"prescribed": (), "spring": ("drive_stiffness", "drive_mass", "creep_speed")}
#: fields that enter through the table build: the roughness shape (hurst, q0, qr, q1, gamma; not differentiable)
#: and the φ_f cut-off (cutoff_gap; differentiable, the tables being smooth in ln(u_c/h_rms))
SHAPE_FIELDS = ("hurst", "q0", "qr", "q1", "gamma", "cutoff_gap")


def _concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


class _ShapeInTables:
    """The ``psd`` of a case inside the solvers, whose spectral shape is already in its tables.

    The solvers take the shape from the tables alone, so they see this one static value for every spectrum and one
    compiled program serves all shapes; anything that would read the spectrum from it raises instead of silently
    falling back to the self-affine fields.
    """

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "<shape in the tables>"

    def __reduce__(self):
        return (_ShapeInTables, ())

    def __getattr__(self, name):
        if name.startswith("__"):  # protocol lookups (copy, pickle) keep their AttributeError meaning
            raise AttributeError(name)
        from .errors import EhlError

        raise EhlError(f"internal: the solvers' case has no spectrum (its shape is in the tables); asked for {name!r}")


SHAPE_IN_TABLES = _ShapeInTables()


class Case(eqx.Module):
    """Rough elastic cylinder on a rigid smooth flat in a lubricant (line contact), SI units.

    Fields (all floats, SI): ``radius`` m, ``load`` N/m, ``youngs_modulus`` Pa, ``poisson_ratio`` –, ``viscosity``
    Pa·s (η0), ``tau_contact`` Pa, ``h_rms`` m, ``hurst`` –, ``q0``/``qr``/``q1`` rad/m, ``gamma`` –,
    ``cutoff_gap`` m; the lubricant's rheology (used only by the model chosen, :mod:`ehl_jax.rheology`):
    ``viscosity_inf`` Pa·s, ``relaxation_time`` s, ``flow_index`` –, ``yasuda_a`` –, ``eyring_stress`` Pa,
    ``pressure_viscosity`` 1/Pa, ``roelands_z`` –, ``roelands_p_ref`` Pa; the rig's drive (used only with
    ``drive="spring"``, :mod:`ehl_jax.solvers.transient._drive`): ``drive_stiffness`` N/m² (spring per unit contact
    length), ``drive_mass`` kg/m, ``creep_speed`` m/s.
    Static: ``placement`` ("stationary": roughness on the still cylinder, the seed's case; "moving": on the
    sliding surface), ``flow_model`` ("persson" or "patir-cheng"), ``rheology`` ("newtonian", "carreau-yasuda",
    "cross", "power-law", "eyring"), ``piezoviscosity`` ("none", "barus", "roelands"), ``drive`` ("prescribed": the
    flat slides with the kinematics; "spring": a transient run's kinematics drive it through a spring and a mass),
    ``name`` and ``psd`` (an optional
    :class:`~ehl_jax.roughness.Tabulated` spectrum whose *shape* replaces the self-affine one; its amplitude is set
    by ``h_rms``).
    """

    radius: Any = 4e-3
    load: Any = 100.0
    youngs_modulus: Any = 3e6
    poisson_ratio: Any = 0.5
    viscosity: Any = 0.1
    tau_contact: Any = 1e6
    h_rms: Any = 1e-6
    hurst: Any = 0.8
    q0: Any = 1e4
    qr: Any = 3e5
    q1: Any = 3e9
    gamma: Any = 0.42
    cutoff_gap: Any = 1e-9
    viscosity_inf: Any = 0.0
    relaxation_time: Any = 0.0
    flow_index: Any = 1.0
    yasuda_a: Any = 2.0
    eyring_stress: Any = 0.0
    pressure_viscosity: Any = 0.0
    roelands_z: Any = 0.6
    roelands_p_ref: Any = 1.96e8
    drive_stiffness: Any = 1e6
    drive_mass: Any = 0.0
    creep_speed: Any = 1e-6
    placement: str = eqx.field(static=True, default="stationary")
    flow_model: str = eqx.field(static=True, default="persson")
    rheology: str = eqx.field(static=True, default="newtonian")
    piezoviscosity: str = eqx.field(static=True, default="none")
    drive: str = eqx.field(static=True, default="prescribed")
    name: str = eqx.field(static=True, default="custom")
    psd: Tabulated | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        self.validate()

    # -- validation -----------------------------------------------------------------------------------------
    def validate(self) -> None:
        """Raise ParameterError (name, value, unit, range) for any invalid concrete field."""
        vals = {k: getattr(self, k) for k in FIELDS}
        conc = {k: float(v) for k, v in vals.items() if _concrete(v) and np.ndim(v) == 0}
        for k in ("radius", "load", "youngs_modulus", "viscosity", "h_rms", "cutoff_gap"):
            if k in conc:
                check_positive(k, conc[k], FIELDS[k][0])
        if "tau_contact" in conc:
            check_positive("tau_contact", conc["tau_contact"], "Pa", allow_zero=True)
        if "poisson_ratio" in conc:
            check_range("poisson_ratio", conc["poisson_ratio"], "-", -1.0, 0.5, lo_open=True, hi_open=False)
        if "gamma" in conc:
            check_range("gamma", conc["gamma"], "-", 0.0, 1.0, lo_open=True, hi_open=False)
        self._validate_rheology(conc)
        self._validate_drive(conc)
        if self.psd is None and all(k in conc for k in ("hurst", "q0", "qr", "q1")):
            validate_self_affine(1.0, conc["hurst"], conc["q0"], conc["qr"], conc["q1"])
        for k, (choices, _) in STATIC_FIELDS.items():
            v = getattr(self, k)
            if v not in choices:
                raise ParameterError(k, v, "", " or ".join(repr(c) for c in choices))

    def _validate_rheology(self, conc: dict) -> None:
        """The fields of the chosen rheology and pressure law (the others are unused and not checked)."""
        used = RHEOLOGY_FIELDS.get(self.rheology, ()) + RHEOLOGY_FIELDS.get(self.piezoviscosity, ())
        for k in used:
            if k not in conc:
                continue
            v, unit = conc[k], FIELDS[k][0]
            why = f"for rheology {self.rheology!r}" if k in RHEOLOGY_FIELDS.get(self.rheology, ()) else \
                f"for piezoviscosity {self.piezoviscosity!r}"
            if k == "viscosity_inf":
                eta0 = conc.get("viscosity", math.inf)
                if not (math.isfinite(v) and 0.0 <= v < eta0):
                    raise ParameterError(k, v, unit, f"[0, viscosity) = [0, {eta0:g}) {why}")
            elif k == "flow_index" and self.rheology == "cross":  # Cross exponent m = 1 − n must be > 0
                check_range(k, v, unit, 0.0, 1.0, lo_open=True, hi_open=True)
            elif k == "flow_index":
                check_range(k, v, unit, 0.0, 2.0, lo_open=True, hi_open=False)
            elif k == "pressure_viscosity":
                check_positive(k, v, unit, allow_zero=True)
            elif not (math.isfinite(v) and v > 0.0):
                raise ParameterError(k, v, unit, f"finite and > 0 {why}")

    def _validate_drive(self, conc: dict) -> None:
        """The fields of a spring drive (unused and not checked with prescribed kinematics)."""
        if self.drive != "spring":
            return
        for k in DRIVE_FIELDS["spring"]:
            if k not in conc:
                continue
            v, unit = conc[k], FIELDS[k][0]
            if k == "drive_mass":
                check_positive(k, v, unit, allow_zero=True)
            elif not (math.isfinite(v) and v > 0.0):
                raise ParameterError(k, v, unit, "finite and > 0 for drive 'spring' (an infinitely stiff drive is "
                                                 "drive 'prescribed')")

    # -- derived quantities ---------------------------------------------------------------------------------
    @property
    def e_star(self):
        """Effective modulus against a rigid flat, E* = E/(1 − ν²), Pa."""
        return self.youngs_modulus / (1.0 - self.poisson_ratio**2)

    @property
    def hertz_half_width(self):
        """Hertz line-contact half-width a = (4wR/(πE*))^½, m."""
        return (4.0 * self.load * self.radius / (math.pi * self.e_star)) ** 0.5

    @property
    def hertz_pressure(self):
        """Hertz peak pressure p_H = 2w/(πa), Pa."""
        return 2.0 * self.load / (math.pi * self.hertz_half_width)

    def spectrum(self):
        """The roughness spectrum (SelfAffine from the fields, or the tabulated shape scaled to h_rms)."""
        h = float(self.h_rms)
        if self.psd is not None:
            return self.psd.scaled(h / self.psd.h_rms)
        return SelfAffine(h, float(self.hurst), float(self.q0), float(self.qr), float(self.q1))

    def shape_spectrum(self, h_ref: float = 1e-6):
        """The spectrum's shape at a reference amplitude h_ref (m): all the tables need. Only the shape fields
        (hurst, q0, qr, q1 or the tabulated shape) must be concrete, so h_rms, E* … may be traced."""
        for k in ("hurst", "q0", "qr", "q1", "gamma"):
            if not _concrete(getattr(self, k)):
                raise ParameterError(
                    k, "<traced>", FIELDS[k][0],
                    "a concrete value: it enters only through the table build, which is not differentiated; "
                    "differentiate with respect to other fields (see ehl_jax.value_and_grad)",
                )
        if self.psd is not None:
            return self.psd.scaled(h_ref / self.psd.h_rms)
        return SelfAffine(h_ref, float(self.hurst), float(self.q0), float(self.qr), float(self.q1))

    # -- construction ---------------------------------------------------------------------------------------
    def replace(self, **changes) -> "Case":
        """A new Case with some fields changed (validated)."""
        unknown = set(changes) - set(FIELDS) - set(STATIC_FIELDS) - {"name", "psd"}
        if unknown:
            raise ParameterError(sorted(unknown)[0], changes[sorted(unknown)[0]], "", f"one of {valid_keys()}")
        return dataclasses.replace(self, **changes)

    def with_psd(self, psd: Tabulated) -> "Case":
        """Use a tabulated spectrum; h_rms is set to its h_rms (change it later to rescale C)."""
        return dataclasses.replace(self, psd=psd, h_rms=psd.h_rms)

    def with_drive(self, stiffness, mass=0.0, length=None, creep_speed=None) -> "Case":
        """A spring drive (``drive="spring"``, rig compliance): ``stiffness`` k and ``mass`` m of the arm per unit
        contact length (N/m², kg/m) or, with the contact ``length`` L (m), the rig's totals (N/m, kg), divided by L
        here; ``creep_speed`` (m/s) optional."""
        if length is not None:
            check_positive("length", length, "m")
            stiffness, mass = stiffness / length, mass / length
        extra = {} if creep_speed is None else {"creep_speed": creep_speed}
        return self.replace(drive="spring", drive_stiffness=stiffness, drive_mass=mass, **extra)

    @classmethod
    def preset(cls, name: str) -> "Case":
        """A named parameter set of the seed paper (see :data:`ehl_jax.presets.PRESETS`)."""
        from .presets import PRESETS

        if name not in PRESETS:
            raise ParameterError("preset", name, "", f"one of {sorted(PRESETS)}")
        return cls(name=name, **PRESETS[name].fields)

    @classmethod
    def from_toml(cls, path: str | Path) -> "Case":
        """Read a flat TOML case file in SI units: optional ``preset = "NAME"`` then any field by name."""
        path = Path(path)
        return cls.from_dict(read_toml(path, "case"), source=str(path))

    @classmethod
    def from_dict(cls, data: dict, source: str = "case") -> "Case":
        data = dict(data)
        base = cls.preset(data.pop("preset")) if "preset" in data else cls()
        spectrum_keys = {k: data.pop(k) for k in SPECTRUM_KEYS if k in data}
        unknown = [k for k in data if k not in FIELDS and k not in STATIC_FIELDS and k != "name"]
        if unknown:
            raise InputFileError(f"{source}: unknown key {unknown[0]!r}; valid keys: {valid_keys()}")
        for k, v in data.items():
            if k in FIELDS and (isinstance(v, bool) or not isinstance(v, (int, float))):
                raise ParameterError(k, v, FIELDS[k][0], "a number in SI units")
            if k in FIELDS:
                data[k] = float(v)
        name = data.pop("name", Path(source).stem if source != "case" else base.name)
        case = dataclasses.replace(base, name=name, **data)
        if spectrum_keys:
            case = case.with_psd(_spectrum_from_keys(spectrum_keys, source))
            if data.get("h_rms") is not None:
                case = case.replace(h_rms=data["h_rms"])
        return case

    @classmethod
    def from_spec(cls, spec: str) -> "Case":
        """A preset name or a path to a TOML case file."""
        from .presets import PRESETS

        if spec in PRESETS:
            return cls.preset(spec)
        if spec.endswith(".toml") or Path(spec).exists():
            return cls.from_toml(spec)
        raise ParameterError("case", spec, "", f"a preset ({', '.join(sorted(PRESETS))}) or a .toml file")

    def to_toml(self, header: str = "") -> str:
        """The case as a TOML case file (every field by name, SI units, a comment with unit and meaning per line)
        that :meth:`from_toml` reads back to an equal Case; a tabulated spectrum is written inline as
        ``psd = {q = [...], C = [...]}``. ``header``: comment lines put first."""

        def num(v: float) -> str:  # the shortest form that reads back exactly; exponents outside 1e-3 ... 1e5
            v = float(v)
            r = repr(v)
            if v != 0 and math.isfinite(v) and not (1e-3 <= abs(v) < 1e5):
                for digits in range(1, 18):
                    m, e = f"{v:.{digits - 1}e}".split("e")
                    if float(f"{m}e{e}") == v:
                        r = f"{m}e{int(e)}"
                        break
            return r if any(c in r for c in ".en") else r + ".0"

        lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
        lines.append(f"name = {_toml_string(self.name)}")
        width = max(len(k) for k in (*FIELDS, *STATIC_FIELDS))
        for k, (unit, meaning) in FIELDS.items():
            lines.append(f"{k:<{width}} = {num(getattr(self, k)):<12}  # {unit}: {meaning}")
        for k, (choices, meaning) in STATIC_FIELDS.items():
            lines.append(f"{k:<{width}} = {_toml_string(getattr(self, k)):<12}  # {' | '.join(choices)}: {meaning}")
        if self.psd is not None:
            q = ", ".join(num(v) for v in np.asarray(self.psd.q))
            c = ", ".join(num(v) for v in np.asarray(self.psd.C_values))
            lines.append("# tabulated spectrum shape: q in rad/m, C in m^4 (rescaled to h_rms)")
            lines.append(f"psd = {{ q = [{q}], C = [{c}] }}")
        return "\n".join(lines) + "\n"

    def to_dict(self) -> dict:
        """Every parameter as plain Python values (for case.json)."""
        d = {k: float(getattr(self, k)) for k in FIELDS}
        d.update({k: getattr(self, k) for k in STATIC_FIELDS})
        d["name"] = self.name
        if self.psd is not None:
            d["psd"] = {"q": self.psd.q.tolist(), "C": self.psd.C_values.tolist()}
        return d


def read_spec_file(path, what: str, keys) -> dict:
    """The table of a specification TOML (a sweep, a design): unknown top-level keys are an InputFileError that
    names the file and lists the valid ``keys``."""
    data = read_toml(Path(path), what)
    unknown = [k for k in data if k not in keys]
    if unknown:
        raise InputFileError(f"{path}: unknown key {unknown[0]!r}; valid keys: {', '.join(keys)}")
    return data


def case_of_spec(spec, path) -> "Case":
    """The ``case`` of a specification file at ``path``: a preset name, or a case TOML relative to that file."""
    from .presets import PRESETS

    if not isinstance(spec, str):
        raise InputFileError(f"{path}: case must be a preset name or a case file name, got {spec!r}")
    if spec not in PRESETS:
        p = Path(spec)
        spec = str(p if p.is_absolute() else Path(path).parent / p)
    return Case.from_spec(spec)


def _toml_string(s: str) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def read_toml(path: Path, what: str) -> dict:
    """The table of a TOML file; a missing or malformed file is an InputFileError naming it (``what``: the kind
    of file, for the message)."""
    try:
        return tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise InputFileError(f"{path}: {what} file not found") from None
    except tomllib.TOMLDecodeError as e:
        raise InputFileError(f"{path}: malformed TOML: {e}") from None


#: case-file keys that give a measured or tabulated spectrum (the shape; h_rms, if given, rescales it)
SPECTRUM_KEYS = ("psd", "psd_file", "topography", "topography_options", "psd_extend", "psd_cut")


def _spectrum_from_keys(keys: dict, source: str) -> Tabulated:
    """The Tabulated spectrum of a case file's spectrum keys, paths relative to the case file.

    ``psd = "psd.csv"`` (or ``psd_file``; q [rad/m], C [m^4] columns) or ``psd = {q = [...], C = [...]}``;
    ``topography = "surf.nc"`` (or a list of files of one surface, stitched) with ``topography_options`` passed to
    the reader; then optionally ``psd_cut = {q_min = ..., q_max = ...}`` and ``psd_extend = {q1 = ..., hurst = ...}``.
    """
    from .roughness import from_topography
    from .roughness.spectrum import load_psd_csv

    def path(p) -> Path:
        if not isinstance(p, str):
            raise InputFileError(f"{source}: a file name (string) expected, got {p!r}")
        q = Path(p)
        return q if q.is_absolute() or source == "case" else Path(source).parent / q

    given = [k for k in ("psd", "psd_file", "topography") if k in keys]
    if len(given) != 1:
        raise InputFileError(f"{source}: give exactly one of psd, psd_file, topography (got {given or 'none'})")
    src = keys[given[0]]
    if given[0] == "topography":
        opts = keys.get("topography_options", {})
        if not isinstance(opts, dict):
            raise InputFileError(f"{source}: topography_options must be a table, e.g. {{ unit = \"um\" }}")
        if "physical_sizes" in opts:
            opts = {**opts, "physical_sizes": tuple(opts["physical_sizes"])}
        files = [path(p) for p in src] if isinstance(src, list) else path(src)
        psd = from_topography(files, **opts)
    elif isinstance(src, dict):
        if set(src) != {"q", "C"}:
            raise InputFileError(f"{source}: psd table needs exactly the keys q (rad/m) and C (m^4)")
        try:
            psd = Tabulated(np.asarray(src["q"], float), np.asarray(src["C"], float))
        except (ParameterError, TypeError, ValueError) as e:
            raise InputFileError(f"{source}: psd: {e}") from None
    else:
        psd = load_psd_csv(path(src))
    for key, allowed in (("psd_cut", ("q_min", "q_max")), ("psd_extend", ("q1", "hurst", "points_per_decade"))):
        opts = keys.get(key)
        if opts is None:
            continue
        if not isinstance(opts, dict) or set(opts) - set(allowed):
            raise InputFileError(f"{source}: {key} must be a table with keys among {', '.join(allowed)}")
        try:
            psd = psd.cut(**opts) if key == "psd_cut" else psd.extend(**opts)
        except ParameterError as e:
            raise InputFileError(f"{source}: {key}: {e}") from None
    return psd


def valid_keys() -> str:
    return ", ".join(["preset", *FIELDS, *STATIC_FIELDS, "name", *SPECTRUM_KEYS])
