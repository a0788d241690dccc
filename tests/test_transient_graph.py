"""The compiled transient march (``engine="graph"``, the default): ``jax.jit`` and ``jax.vmap`` of
:func:`ehl_jax.transient`, and loud failures.

(In ``test_transient.py``, which runs on the default engine: the same answers as the Python driver,
``test_graph_engine_matches_python_engine``, and reverse-mode gradients through the compiled march against central
differences, ``test_gradient_of_mean_friction_matches_finite_differences``.)
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ehl_jax as ej
from ehl_jax.errors import ParameterError
from ehl_jax.kinematics import AccelDecel, Constant, Sinus
from ehl_jax.solvers.transient import transient

NUM = ej.Numerics(n_cells=80)
DEFAULT = ej.Case.preset("default")
KIN = Sinus(1.0, 1.0)


def _trapz(r):
    return float(np.trapezoid(np.asarray(r.mu), np.asarray(r.t)))



def test_jit_and_vmap_of_transient_match_the_concrete_runs():
    """``jax.jit(jax.vmap(...))`` over the boundary shear stress τ1: each member equals its concrete run; past
    ``n_points`` the arrays repeat the last point (t = t_end), so time integrals are unchanged. τ1 only scales the
    contact friction (the mechanics do not depend on it): μ_contact ∝ τ1, the gaps and μ_fluid unchanged."""
    T = 0.05
    taus = (1e6, 3e6)
    refs = [transient(DEFAULT.replace(tau_contact=t), KIN, T, numerics=NUM, error_check=False) for t in taus]
    tabs = ej.tables(DEFAULT)
    run = jax.jit(jax.vmap(lambda tau: transient(DEFAULT.replace(tau_contact=tau), KIN, T, numerics=NUM,
                                                 tables=tabs, max_steps=512)))
    b = run(jnp.asarray(taus))
    assert b.mu.shape[0] == 2 and b.mu.shape[1] >= 512
    assert np.all(np.asarray(b.result._value) == ej.RESULTS.successful._value)  # a status per member
    assert refs[0].successful and refs[0].result == ej.RESULTS.successful and np.isnan(refs[0].fallback_time)
    for i, ref in enumerate(refs):
        n = int(b.n_points[i])
        assert n == ref.t.size
        # the batched program's round-off moves each root within the Newton tolerance (its guess, the quadratic
        # through three states, amplifies it), and the step control reads μ of those roots: measured 2e-10 in t
        # and 1.2e-10 in μ relative, 1e-13 with the linear guess
        np.testing.assert_allclose(np.asarray(b.t[i, :n]), ref.t, rtol=1e-9)
        np.testing.assert_allclose(np.asarray(b.mu[i, :n]), np.asarray(ref.mu), rtol=1e-8, atol=1e-12)
        assert np.all(np.asarray(b.t[i, n:]) == T) and np.all(np.asarray(b.mu[i, n:]) == np.asarray(b.mu[i, n - 1]))
        assert float(jnp.trapezoid(b.mu[i], b.t[i])) == pytest.approx(_trapz(ref), rel=1e-10)
    # (the adaptive steps differ between the members: compare at t_end, a node of both, to their time error)
    a, b3 = refs
    assert float(b3.min_gap[-1]) == pytest.approx(float(a.min_gap[-1]), rel=1e-3)
    assert float(b3.mu_contact[-1]) == pytest.approx(3.0 * float(a.mu_contact[-1]), rel=1e-3)
    assert float(b3.mu_fluid[-1]) == pytest.approx(float(a.mu_fluid[-1]), rel=1e-3)


def test_progress_bar_outside_jit_follows_the_run_and_leaves_the_answer_unchanged(monkeypatch):
    """With a bar the march stops every PROGRESS_STEPS accepted steps and the bar is updated between calls; each call
    resumes the step control where the last stopped, so the run is the one without a bar, bit for bit. The program
    holds no host callback, so it is written to the persistent compilation cache (and can be exported)."""
    from ehl_jax.solvers.transient import _graph

    class Bar:
        def __init__(self, total):
            self.total, self.n, self.updates, self.closed = total, 0.0, 0, False

        def update(self, dt):
            self.n += dt
            self.updates += 1

        def close(self):
            self.closed = True

    bars = []
    monkeypatch.setattr(_graph, "_progress_bar", lambda t_end: bars.append(Bar(t_end)) or bars[-1])
    T = 0.05
    plain = transient(DEFAULT, KIN, T, numerics=NUM, error_check=False, progress=False)
    assert not bars and plain.steps > 2 * _graph.PROGRESS_STEPS  # several calls below
    barred = transient(DEFAULT, KIN, T, numerics=NUM, error_check=False, progress=True)
    np.testing.assert_array_equal(barred.t, plain.t)
    np.testing.assert_array_equal(np.asarray(barred.mu), np.asarray(plain.mu))
    (bar,) = bars
    assert bar.closed and bar.n == pytest.approx(T, rel=1e-12)
    assert bar.updates >= plain.steps // _graph.PROGRESS_STEPS
    # JAX writes no program with a host callback to its persistent cache: the march's program is there
    from ehl_jax._config import cache_root

    assert list((cache_root() / "xla").glob("jit__march_impl-*"))


def test_graph_engine_bad_input_and_limits_are_loud():
    with pytest.raises(ParameterError, match="max_steps"):
        transient(DEFAULT, KIN, 0.05, numerics=NUM, max_steps=20, error_check=False)
    # throw=False: the run up to its last accepted step, with its status instead of the error
    part = transient(DEFAULT, KIN, 0.05, numerics=NUM, max_steps=20, error_check=False, throw=False)
    assert part.result == ej.RESULTS.max_steps_reached and not part.successful
    assert part.steps == 20 and part.t[-1] < 0.05 and "max_steps" in part.message
    assert isinstance(part.failure, ParameterError) and np.all(np.isfinite(np.asarray(part.mu)))
    with pytest.raises(ParameterError, match="engine"):
        transient(DEFAULT, KIN, 0.05, numerics=NUM, engine="fortran")
    with pytest.raises(ParameterError, match="tables"):  # inside jax.jit the tables must be given
        jax.jit(lambda c: transient(c, KIN, 0.05, numerics=NUM).mu)(DEFAULT)
    with pytest.raises(ParameterError, match="engine"):  # the python engine cannot run inside jax.jit
        jax.jit(lambda c: transient(c, KIN, 0.05, numerics=NUM, tables=ej.tables(DEFAULT), engine="python").mu)(
            DEFAULT)


def test_graph_step_that_cannot_converge_is_reported():
    """One Newton iteration per attempt cannot reach the squeeze-film pressure from a pressure-free film (the load
    balance is algebraic): every sub-step fails, then the L-stable fallback (BDF2 from the failed step) fails as
    well, and ConvergenceError names the time, the speed, the residuals and the fallback (never NaN output, never a
    partial result)."""
    rigid = ej.Case(radius=0.01, load=100.0, youngs_modulus=1e12, poisson_ratio=0.0, viscosity=0.1,
                    tau_contact=0.0, h_rms=1e-9)
    with pytest.raises(ej.ConvergenceError) as e:
        transient(rigid, Constant(0.0), 0.02, initial=2e-6, numerics=ej.Numerics(n_cells=80, max_iter=1),
                  error_check=False, engine="graph")
    msg = str(e.value)
    assert "t = " in msg and "v = " in msg and "residuals" in msg and "engine 'graph'" in msg
    info = e.value.info
    assert 0 < info["time"] <= 0.02 and info["speed"] == 0.0 and len(info["residuals"]) == 3
    assert np.all(np.isfinite(info["residuals"]))
    assert "with BDF2 from t = " in msg and 0 <= info["fallback_time"] <= info["time"]
    assert "BDF2 from t = 0, tried next" in msg  # and the whole run repeated with BDF2
    # throw=False: the accepted steps before the failure, the status, and the error that was not raised
    part = transient(rigid, Constant(0.0), 0.02, initial=2e-6, numerics=ej.Numerics(n_cells=80, max_iter=1),
                     error_check=False, engine="graph", throw=False)
    assert part.result == ej.RESULTS.step_failed and not part.successful
    assert isinstance(part.failure, ej.ConvergenceError) and str(part.failure) == part.message == msg
    assert part.t[-1] < info["time"] and np.all(np.isfinite(np.asarray(part.central_gap)))


def test_ramp_nodes_are_found_inside_a_jit_trace():
    """The time nodes of an accelerate–decelerate ramp (its corners) come from its concrete fields also while
    ``jax.jit`` traces the run (there jnp arithmetic on them would give tracers, and the nodes must be numbers)."""
    from ehl_jax.kinematics import canonical

    kin = AccelDecel(acceleration=0.1, v_max=-0.05)
    seen = {}

    def f(x):
        seen["bp"] = kin.breakpoints(2.0)
        seen["end"] = kin.natural_end()[0]
        return canonical(kin).v(x)

    v = jax.jit(f)(0.25)
    np.testing.assert_allclose(seen["bp"], [0.0, 0.5, 1.0])
    assert seen["end"] == pytest.approx(1.0)
    np.testing.assert_allclose(float(v), -0.025)


def test_chord_steps_on_the_last_factors_form_fewer_jacobians_for_the_same_steps():
    """On one given time grid both engines solve the same implicit steps; the compiled march starts each step with
    chord steps on the last converged solve's factors and forms a Jacobian only where they stop contracting, the
    Python engine forms one per Newton iteration. The answers agree to the Newton tolerance's level; the march
    forms fewer Jacobians."""
    grid = np.linspace(0.0, 0.05, 101)
    gr = transient(DEFAULT, KIN, 0.05, numerics=NUM, time_grid=grid, error_check=False, engine="graph")
    py = transient(DEFAULT, KIN, 0.05, numerics=NUM, time_grid=grid, error_check=False, engine="python")
    np.testing.assert_array_equal(gr.t, py.t)
    scale = float(np.max(np.abs(np.asarray(py.mu))))
    assert np.max(np.abs(np.asarray(gr.mu) - np.asarray(py.mu))) < 1e-6 * scale
    np.testing.assert_allclose(np.asarray(gr.min_gap), np.asarray(py.min_gap), rtol=1e-6)
    assert int(np.sum(gr.iterations)) < 0.8 * int(np.sum(py.iterations)), (gr.iterations, py.iterations)


def _equations(jaxpr):
    """The equations of a jaxpr with those of every jaxpr nested in it (scan, while, cond, pjit bodies)."""
    from jax.extend.core import ClosedJaxpr, Jaxpr

    for eqn in jaxpr.eqns:
        yield eqn
        for v in eqn.params.values():
            for sub in v if isinstance(v, (tuple, list)) else (v,):
                if isinstance(sub, ClosedJaxpr):
                    sub = sub.jaxpr
                if isinstance(sub, Jaxpr):
                    yield from _equations(sub)


def test_the_adjoint_factorises_one_jacobian_per_step_and_inverts_the_kernel_once():
    """The backward pass of the compiled march, traced (``jax.make_jaxpr`` of ``jax.grad``): inside its loop over
    steps there is one LU, the step's Jacobian; the kernel inverse of the "elastic" solver is computed once outside
    the loop (inside, XLA would redo it at every step: it is not hoisted out of the loop's conditional)."""
    tab = ej.tables(DEFAULT)

    def f(tau):
        return jnp.mean(transient(DEFAULT.replace(tau_contact=tau), KIN, 0.05, numerics=ej.Numerics(n_cells=24),
                                  tables=tab, progress=False, error_check=False, max_steps=64).mu)

    jaxpr = jax.make_jaxpr(jax.grad(f))(1e6).jaxpr
    adjoint = [e for e in _equations(jaxpr) if e.primitive.name in ("pjit", "jit")
               and e.params.get("name") == "_chunk_adjoint"]
    assert len(adjoint) == 1
    inner = adjoint[0].params["jaxpr"].jaxpr
    loops = [e for e in inner.eqns if e.primitive.name in ("scan", "while")]
    assert len(loops) == 1
    in_loop = sum(e.primitive.name == "lu" for e in _equations(loops[0].params["jaxpr"].jaxpr))
    outside = sum(e.primitive.name == "lu" for e in _equations(inner)) - in_loop
    assert (in_loop, outside) == (1, 1), (in_loop, outside)


def test_the_step_guess_is_the_quadratic_through_three_states_and_the_line_after_a_restart():
    """``_predictor``: exact for a state quadratic in t when both earlier steps are usable (h2 > 0), the line
    through the last two (weight wex) when only the last one is (h2 = 0: the step before it crossed a restart), the
    last state when wex = 0; the reach is capped at twice the last step, as the line's."""
    from ehl_jax.solvers.transient._compiled import _predictor

    q = lambda t: jnp.asarray([1.0 + 2.0 * t - 3.0 * t**2, -t**2])  # noqa: E731
    t0, h1, h2, dt = 0.7, 0.05, 0.08, 0.07
    y, yp, ypp = q(t0), q(t0 - h1), q(t0 - h1 - h2)
    np.testing.assert_allclose(np.asarray(_predictor(y, yp, ypp, dt, h1, h2, dt / h1)), np.asarray(q(t0 + dt)),
                               rtol=1e-13)
    np.testing.assert_allclose(np.asarray(_predictor(y, yp, ypp, 5 * h1, h1, h2, 2.0)), np.asarray(q(t0 + 2 * h1)),
                               rtol=1e-13)
    lin = y + (dt / h1) * (y - yp)
    np.testing.assert_allclose(np.asarray(_predictor(y, yp, ypp, dt, h1, 0.0, dt / h1)), np.asarray(lin), rtol=1e-15)
    np.testing.assert_array_equal(np.asarray(_predictor(y, yp, ypp, dt, h1, h2, 0.0)), np.asarray(y))
