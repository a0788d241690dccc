"""Robustness benchmark: random realistic cases, a steady Stribeck curve and a transient each.

Cases are drawn (seeded) from the ranges a tribologist brings: R 1–50 mm, w 10–3000 N/m, E 1–100 MPa
(ν = 0.5) or 1–210 GPa (ν = 0.3), η 1e-3–1 Pa·s, τ1 0.1–10 MPa, h_rms 3 nm–5 µm (log-uniform), three spectral
shapes; plus the named extremes (1 nm glass on the soft cylinder, 5 µm sandblasted, steel on steel, a nearly
rigid cylinder, a contact of a few asperities). Each case: a 24-speed Stribeck curve 1e-6…10 m/s with v = 0 in
front; the first ``--transients`` cases also a transient from the dry start (a sinus or an
accelerate–decelerate ramp). Checks: converged (no exception), every output finite, load balance
∫(p_cont + p_fluid)dx = w to 1e-6, p_fluid ≥ −1e-6 p_ref, |μ_fluid| below a bound from the model's own terms
(:func:`ehl_jax.friction.fluid_friction_bound`: a finite but absurd friction counts as a failure).

Prints a table of failures by regime (Λ = film estimate / h_rms − 1 at the failing speed: < 1 boundary, 1–3
mixed, > 3 full film; v = 0 or the first speed: dry start), the non-finite count and the time per case; writes
robustness.json.

    python benchmarks/robustness.py [--cases 200] [--transients 40] [--cells 320] [--seed 0] [--max-steps N]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import traceback

sys.path.insert(0, os.path.dirname(__file__))

import numpy as np  # noqa: E402
from _machine import machine, write_json  # noqa: E402

import ehl_jax as ej  # noqa: E402
from ehl_jax.friction import fluid_friction_bound  # noqa: E402
from ehl_jax.line_contact.grid import make_grid  # noqa: E402
from ehl_jax.solvers.transient import film_estimate  # noqa: E402

#: spectral shapes (H, q0, qr, q1 in rad/m): the seed's §3 shape, the IFAS printed shape, a ground one
SHAPES = {
    "seed": dict(hurst=0.8, q0=1e4, qr=3e5, q1=3e9),
    "ifas": dict(hurst=0.8, q0=311.0, qr=311.0, q1=5.9e7),
    "ground": dict(hurst=0.6, q0=2e4, qr=2e5, q1=1e9),
}
SPEEDS = np.concatenate([[0.0], np.geomspace(1e-6, 10.0, 24)])

NAMED = {
    "glass-1nm-soft": dict(h_rms=1e-9),
    "glass-3nm-soft": dict(h_rms=3e-9),
    "pdms-10nm-soft": dict(h_rms=10e-9),
    "sandblasted-5um": dict(h_rms=5e-6, load=3000.0),
    "steel-on-steel": dict(radius=0.05, load=3000.0, youngs_modulus=210e9, poisson_ratio=0.3, viscosity=0.05,
                           h_rms=3e-9),
    "rigid-smooth": dict(radius=5e-3, load=80.0, youngs_modulus=3e12, poisson_ratio=0.3, viscosity=0.05,
                         h_rms=1e-9),
    "light-one-asperity": dict(load=0.01, h_rms=5e-6),
}


def log_uniform(rng, lo, hi):
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def random_case(rng, k: int) -> ej.Case:
    shape = list(SHAPES)[k % len(SHAPES)]
    hard = rng.uniform() < 0.5
    fields = dict(
        radius=log_uniform(rng, 1e-3, 50e-3), load=log_uniform(rng, 10.0, 3000.0),
        youngs_modulus=log_uniform(rng, 1e9, 210e9) if hard else log_uniform(rng, 1e6, 100e6),
        poisson_ratio=0.3 if hard else 0.5, viscosity=log_uniform(rng, 1e-3, 1.0),
        tau_contact=log_uniform(rng, 0.1e6, 10e6), h_rms=log_uniform(rng, 3e-9, 5e-6), **SHAPES[shape],
    )
    return ej.Case(name=f"random-{k:03d}-{shape}", **fields)


def regime(case, v, first: bool) -> str:
    if first:
        return "dry start"
    lam = film_estimate(case, v) / float(case.h_rms) - 1.0
    return "boundary" if lam < 1 else ("mixed" if lam < 3 else "full film")


def check_curve(case, curve, num) -> list[str]:
    """Non-finite outputs, load balance, p_fluid ≥ 0 and the bound of μ_fluid of a Stribeck result."""
    problems = []
    for name in ("mu", "mu_contact", "mu_fluid", "solid_load_ratio", "min_gap", "central_gap", "gap", "p_fluid",
                 "p_cont", "shear_stress", "contact_area"):
        a = np.asarray(getattr(curve, name))
        if not np.all(np.isfinite(a)):
            problems.append(f"non-finite {name}")
    for i in range(len(curve.speed)):
        g = make_grid(float(curve.ell[i]), num)
        dx = np.asarray(g.dx)
        p = np.asarray(curve.p_cont[i]) + np.asarray(curve.p_fluid[i])
        bal = float(np.sum(p * dx)) / float(case.load) - 1.0
        if not abs(bal) <= 1e-6:
            problems.append(f"load balance {bal:.2e} at v = {curve.speed[i]:.3g}")
        p_ref = 2 * float(case.load) / (math.pi * float(curve.ell[i]))
        if not float(np.min(np.asarray(curve.p_fluid[i]))) >= -1e-6 * p_ref:
            problems.append(f"p_fluid < 0 at v = {curve.speed[i]:.3g}")
        bound = fluid_friction_bound(case, curve.speed[i], g.x, g.dx, curve.gap[i], curve.p_fluid[i])
        if not abs(float(curve.mu_fluid[i])) <= bound:
            problems.append(f"mu_fluid = {float(curve.mu_fluid[i]):.3g} above its bound {bound:.3g} at "
                            f"v = {curve.speed[i]:.3g}")
    return problems


class _Skip(Exception):
    pass


def run_case(case, num, transient: int | None, steady: bool = True, max_steps: int | None = None):
    row = dict(name=case.name, h_rms=float(case.h_rms), E=float(case.youngs_modulus), load=float(case.load),
               radius=float(case.radius), viscosity=float(case.viscosity))
    t0 = time.perf_counter()
    try:
        if not steady:
            raise _Skip
        curve = ej.stribeck(case, SPEEDS, numerics=num)
        probs = check_curve(case, curve, num)
        row.update(steady="ok" if not probs else "bad", problems=probs,
                   nonfinite=sum("non-finite" in p for p in probs))
        row["mu_range"] = [float(np.min(curve.mu)), float(np.max(curve.mu))]
    except _Skip:
        row.update(steady="skipped", nonfinite=0)
    except ej.ConvergenceError as e:
        v = e.info.get("speed")
        first = v is not None and v == SPEEDS[0]
        row.update(steady="failed", regime=regime(case, v, first) if v is not None else "?", speed=v,
                   error=str(e)[:400], nonfinite=0)
    except Exception as e:  # noqa: BLE001 - a crash is a failure of its own kind
        row.update(steady="crashed", regime="crash", error=f"{type(e).__name__}: {e}"[:400], nonfinite=0,
                   traceback=traceback.format_exc()[-800:])
    row["steady_s"] = time.perf_counter() - t0
    if transient is not None:
        t0 = time.perf_counter()
        if transient % 2 == 0:
            kin, t_end = ej.Sinus(amplitude=0.5, frequency=1.0), 1.0
        else:
            kin, t_end = ej.AccelDecel(acceleration=2.0, v_max=1.0), 1.0
        try:
            r = ej.transient(case, kin, t_end, numerics=num, error_check=False, progress=False, max_steps=max_steps)
            bad = sum(int(not np.all(np.isfinite(np.asarray(getattr(r, k)))))
                      for k in ("mu", "min_gap", "solid_load_ratio"))
            fb = float(r.fallback_time)
            row.update(transient="ok" if bad == 0 else "bad", transient_nonfinite=bad, transient_steps=r.steps,
                       fallback_time=fb if math.isfinite(fb) else None)
        except Exception as e:  # noqa: BLE001
            row.update(transient="failed", transient_error=f"{type(e).__name__}: {e}"[:400], transient_nonfinite=0,
                       transient_reason="max_steps" if "max_steps" in str(e) else type(e).__name__)
        row["transient_s"] = time.perf_counter() - t0
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=200, help="random cases (besides the named extremes)")
    ap.add_argument("--transients", type=int, default=40, help="cases that also run a transient")
    ap.add_argument("--cells", type=int, default=320)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-named", action="store_true", help="skip the named extreme cases")
    ap.add_argument("--transients-only", action="store_true", help="skip the steady curves (transients only)")
    ap.add_argument("--start", type=int, default=0, help="skip the first START cases (continue a run)")
    ap.add_argument("--max-steps", type=int, default=None,
                    help="accepted steps per transient at most (a run that needs more is reported as failed)")
    ap.add_argument("--out", default="robustness.json")
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    num = ej.Numerics(n_cells=args.cells)
    base = ej.Case.preset("default")
    cases = [] if args.no_named else [base.replace(name=k, **v) for k, v in NAMED.items()]
    cases += [random_case(rng, k) for k in range(args.cases)]
    rows = []
    t_all = time.perf_counter()
    for i, case in enumerate(cases):
        if args.transients_only and i >= args.transients:
            break
        if i < args.start:
            continue
        row = run_case(case, num, i if i < args.transients else None, steady=not args.transients_only,
                       max_steps=args.max_steps)
        rows.append(row)
        tr = f" transient {row['transient']} ({row['transient_s']:.1f} s)" if "transient" in row else ""
        if row.get("fallback_time") is not None:
            tr += f" [BDF2 from t = {row['fallback_time']:.4g} s]"
        print(f"{i:4d} {case.name:28s} h={row['h_rms']:.2e} E={row['E']:.2e} w={row['load']:.3g} "
              f"steady {row['steady']} ({row['steady_s']:.1f} s){tr}"
              + (f"  [{row.get('regime')} v={row.get('speed')}] {row.get('error', '')[:160]}"
                 if row["steady"] in ("failed", "crashed") else "")
              + (f"  {row['problems'][:3]}" if row.get("problems") else "")
              + (f"  [transient] {row['transient_error'][:200]}" if row.get("transient") == "failed" else ""),
              flush=True)
    wall = time.perf_counter() - t_all
    m = machine()
    steady_fail = [r for r in rows if r["steady"] not in ("ok", "skipped")]
    by_regime: dict[str, int] = {}
    for r in steady_fail:
        key = r.get("regime", "checks") if r["steady"] != "bad" else "checks"
        by_regime[key] = by_regime.get(key, 0) + 1
    trans = [r for r in rows if "transient" in r]
    trans_fail = [r for r in trans if r["transient"] != "ok"]
    nonfinite = sum(r.get("nonfinite", 0) + r.get("transient_nonfinite", 0) for r in rows)
    times = np.asarray([r["steady_s"] for r in rows if r["steady"] != "skipped"] or [0.0])
    print(f"\nmachine: {m['cpu']}, {m['cores']} cores, jax {m['jax']} ({m['backend']}); {args.cells} cells; "
          f"seed {args.seed}; {len(SPEEDS)} speeds (0, then 1e-6…10 m/s)")
    print(f"{'':24s}{'cases':>7s}{'failed':>8s}")
    n_steady = sum(r["steady"] != "skipped" for r in rows)
    print(f"{'steady Stribeck curves':24s}{n_steady:7d}{len(steady_fail):8d}   by regime: "
          + (", ".join(f"{k} {v}" for k, v in sorted(by_regime.items())) or "-"))
    n_fb = sum(r.get("fallback_time") is not None for r in trans)
    reasons: dict[str, int] = {}
    for r in trans_fail:
        why = r.get("transient_reason", r["transient"])
        reasons[why] = reasons.get(why, 0) + 1
    print(f"{'transients':24s}{len(trans):7d}{len(trans_fail):8d}   {n_fb} of them finished through the "
          "L-stable (BDF2) fallback" + (f"; failures: {reasons}" if reasons else ""))
    t_times = np.asarray([r["transient_s"] for r in trans] or [0.0])
    if trans:
        print(f"time per transient: median {np.median(t_times):.1f} s, max {t_times.max():.1f} s; steps median "
              f"{np.median([r.get('transient_steps', 0) for r in trans]):.0f}")
    print(f"non-finite values: {nonfinite}")
    print(f"time per steady curve: median {np.median(times):.2f} s, max {times.max():.1f} s (first calls "
          f"include compiling); total {wall:.0f} s")
    write_json(args.out, {"machine": m, "cells": args.cells, "seed": args.seed, "speeds": SPEEDS.tolist(),
                          "max_steps": args.max_steps,
                          "rows": rows, "steady_failed": len(steady_fail), "by_regime": by_regime,
                          "transients": len(trans), "transient_failed": len(trans_fail), "nonfinite": nonfinite,
                          "transient_fallbacks": n_fb,
                          "wall_s": wall})


if __name__ == "__main__":
    main()
