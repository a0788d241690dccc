"""``ehl-jax psd``: the power spectrum of measured topography files, with a self-affine fit (CSV + PNG + JSON)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import io
from ..errors import ParameterError
from ._common import (
    EXIT_OK,
    Progress,
    _out_dir,
)


def _configure_psd(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="topography file(s) of one surface (stitched if several), or a psd.csv (q [rad/m], C [m^4])")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    p.add_argument("--unit", default=None, help="height/length unit when the file gives none (m, mm, um, nm)")
    p.add_argument("--size", default=None, metavar="LX[,LY]",
                   help="physical size in --unit when the file gives none")
    p.add_argument("--extend-q1", type=float, default=None, metavar="Q1",
                   help="extend the spectrum with a self-affine tail up to Q1 rad/m")
    p.add_argument("--hurst", type=float, default=None, help="Hurst exponent of that tail (default: top-decade fit)")


def cmd_psd(args: argparse.Namespace) -> int:
    """``ehl-jax psd``: psd.csv, psd.png and psd.json (written last) of one or several topography files."""
    import json
    import warnings

    from ..plotting import plot_psd
    from ..roughness import ResolutionWarning, fit_self_affine, from_topography, load_psd_csv
    from ..roughness.measured import resolution_note
    from ..roughness.spectrum import write_psd_csv

    say = Progress(args.quiet)
    out = _out_dir(args.out)
    opts = {}
    if args.unit is not None:
        opts["unit"] = args.unit
    if args.size is not None:
        try:
            opts["physical_sizes"] = tuple(float(x) for x in args.size.split(","))
        except ValueError:
            raise ParameterError("--size", args.size, args.unit or "", "LX or LX,LY (numbers)") from None
    files = [Path(f) for f in args.files]
    if len(files) == 1 and files[0].suffix.lower() == ".csv":
        psd = load_psd_csv(files[0])
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ResolutionWarning)
            psd = from_topography(files if len(files) > 1 else files[0], **opts)
        say(resolution_note(psd))
    if args.extend_q1 is not None:
        psd = psd.extend(args.extend_q1, hurst=args.hurst)
    fit = fit_self_affine(psd)
    out.mkdir(parents=True, exist_ok=True)
    (out / "psd.json").unlink(missing_ok=True)
    write_psd_csv(out / "psd.csv", psd)
    plot_psd(psd, out / "psd.png", fit=fit, title=", ".join(f.name for f in files))
    record = dict(command=args.argv, files=[str(f) for f in files], h_rms_m=psd.h_rms, rms_slope=psd.rms_slope,
                  q_min=psd.q_min, q_max=psd.q_max, self_affine=fit.case_fields(), stderr=fit.stderr,
                  residual_rms=fit.residual_rms, roll_off=fit.roll_off)
    with io.atomic_path(out / "psd.json") as tmp:
        Path(tmp).write_text(json.dumps(record, indent=2))
    print(fit.summary())
    say(f"wrote {out / 'psd.csv'}, {out / 'psd.png'}, {out / 'psd.json'}")
    return EXIT_OK
