"""``ehl-jax presets [NAME [--toml]]``: the named parameter sets as tables, one in full, or as a TOML case file."""

from __future__ import annotations

import argparse

from ..errors import ParameterError
from ._common import (
    EXIT_OK,
)


def _configure_presets(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", default=None, metavar="NAME",
                   help="a case or transient preset: print its full description and values (default: list all)")
    p.add_argument("--toml", action="store_true",
                   help="with NAME: print the case as a TOML case file to copy and edit (ehl-jax ... CASE.toml)")


#: the columns of the case-preset table: (header, field, scale to the shown unit)
_PRESET_COLUMNS = (("R mm", "radius", 1e3), ("w N/m", "load", 1.0), ("E MPa", "youngs_modulus", 1e-6),
                   ("eta Pa s", "viscosity", 1.0), ("tau1 MPa", "tau_contact", 1e-6), ("h_rms um", "h_rms", 1e6),
                   ("H", "hurst", 1.0))


def _table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    return "\n".join(line.rstrip() for line in [fmt.format(*header), fmt.format(*("-" * w for w in widths)),
                                                 *(fmt.format(*r) for r in rows)])


def _first_sentence(text: str) -> str:
    import re

    first = re.split(r"(?<!Fig)(?<!Figs)\. ", text)[0].rstrip(".")
    return first if len(first) <= 64 else first[:63].rstrip(" ,;") + "…"


def cmd_presets(args: argparse.Namespace) -> int:
    """``ehl-jax presets [NAME [--toml]]``: the two preset tables, one preset in full, or its TOML."""
    from ..case import Case
    from ..presets import PRESETS
    from ..transient_presets import PRESETS as TRANSIENT

    if args.name is None:
        if args.toml:
            raise ParameterError("--toml", True, "", "with a preset NAME ('ehl-jax presets NAME --toml')")
        rows = [[name, p.title or _first_sentence(p.description),
                 *(f"{float(p.fields[f]) * k:g}" for _, f, k in _PRESET_COLUMNS)] for name, p in PRESETS.items()]
        print("case presets (ehl-jax tables|stribeck NAME ...):")
        print(_table(rows, ["name", "summary", *(h for h, _, _ in _PRESET_COLUMNS)]))
        rows = [[name, p.case, p.kinematics.describe(), f"{p.t_end:g}", _first_sentence(p.description)]
                for name, p in TRANSIENT.items()]
        print("\ntransient presets (ehl-jax transient NAME ...):")
        print(_table(rows, ["name", "case", "kinematics", "t_end s", "summary"]))
        print("\n'ehl-jax presets NAME' prints one in full; '--toml' prints a case preset as an editable TOML file.")
        return EXIT_OK
    if args.name in PRESETS:
        case, desc, extra = Case.preset(args.name), PRESETS[args.name].description, ""
    elif args.name in TRANSIENT:
        tp = TRANSIENT[args.name]
        case, desc = tp.load_case(), tp.description
        extra = (f"kinematics: {tp.kinematics.describe()}\nt_end: {tp.t_end:g} s"
                 + (f"\nwindow shown: {tp.window[0]:g} ... {tp.window[1]:g} s" if tp.window else "")
                 + f"\ncase preset: {tp.case}")
    else:
        raise ParameterError("preset", args.name, "", f"one of {', '.join([*PRESETS, *TRANSIENT])}")
    if args.toml:
        import textwrap

        head = (f"ehl-jax case file from preset {args.name!r} (SI units); edit it and run e.g. 'ehl-jax stribeck "
                f"THIS.toml --out DIR'.\n{desc}")
        print(case.to_toml(header="\n".join(textwrap.fill(part, 110) for part in head.split("\n"))), end="")
        return EXIT_OK
    print(f"{args.name}: {desc}")
    if extra:
        print(extra)
    print()
    print(case.to_toml(), end="")
    return EXIT_OK
