"""Tripping reference (6.13-6.14): distance, peak acceleration, continuity, derivatives."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxtrip.model.params import TripParams
from jaxtrip.model.reference import check_reference, make_reference, ramp_constants, reference

CASES = [(1.0, 0.25, 1.0), (1.0, 0.25, -1.0), (0.5, 0.1, 1.0), (1.4, 0.25, -1.0), (0.3, 0.5, 1.0),
         (2.0, 1.0, 1.0)]


def _trip(v, a, d, **kw):
    return TripParams(v_peak=v, a_peak=a, direction=d, **kw)


@pytest.mark.parametrize("v,a,d", CASES)
def test_distance_equals_stand_length(v, a, d):
    with jax.enable_x64(True):
        ref = make_reference(_trip(v, a, d))
        t = jnp.linspace(0.0, float(ref.t3) + 5.0, 200_001)
        out = reference(ref, t)
        dist = float(jnp.trapezoid(out.velocity, t))
        assert abs(dist - d * 30.0) < 1e-3                       # integral (6.14)
        assert abs(float(out.position[-1]) - d * 30.0) < 1e-3    # analytic position
        assert float(out.position[0]) == 0.0 and float(out.velocity[0]) == 0.0
        assert abs(float(jnp.max(jnp.abs(out.velocity))) - v) < 1e-9
        # peak acceleration = a_peak (exact by construction; 2 % asked)
        assert abs(float(jnp.max(jnp.abs(out.acceleration))) - a) < 0.02 * a
        assert np.isclose(float(jnp.max(d * out.acceleration)), a, rtol=1e-4)
        assert np.isclose(float(jnp.min(d * out.acceleration)), -a, rtol=1e-4)
    # float32 too
    ref32 = make_reference(_trip(v, a, d))
    assert abs(float(reference(ref32, ref32.t3 + 1.0).position) - d * 30.0) < 1e-3


def test_break_points_and_thesis_k():
    ref = make_reference(TripParams())
    X, s1, D, c = ramp_constants()
    assert np.isclose(float(ref.t1 - ref.t0), c * 1.0 / 0.25, rtol=1e-6)
    assert np.isclose(float(ref.t3 - ref.t2), float(ref.t1 - ref.t0), rtol=1e-6)
    assert np.isclose(float(ref.t0), 2.0)
    # k within 1.5 % of the thesis's pure-logistic rule k = 4 a / v
    assert abs(float(ref.k) / (4 * 0.25 / 1.0) - 1) < 0.015


@pytest.mark.parametrize("v,a,d", CASES[:3])
def test_continuity_at_break_points(v, a, d):
    with jax.enable_x64(True):
        ref = make_reference(_trip(v, a, d))
        for tb in (ref.t0, ref.t1, ref.t2, ref.t3):
            lo, hi = reference(ref, tb - 1e-6), reference(ref, tb + 1e-6)
            assert abs(float(hi.position - lo.position)) < 1e-5
            assert abs(float(hi.velocity - lo.velocity)) < 1e-9
            assert abs(float(hi.acceleration - lo.acceleration)) < 1e-8
            # the jerk steps at the ramp ends by v k^2 sigma''(X)/D, i.e. about 4e-3 a k
            assert abs(float(hi.jerk - lo.jerk)) < 5e-3 * a * float(ref.k)


def test_derivatives_match_finite_differences():
    with jax.enable_x64(True):
        ref = make_reference(_trip(1.0, 0.25, -1.0))
        t = jnp.linspace(0.0, float(ref.t3) + 2.0, 5001)
        h = 1e-5
        o, op, om = reference(ref, t), reference(ref, t + h), reference(ref, t - h)
        fd_v = (op.position - om.position) / (2 * h)
        fd_a = (op.velocity - om.velocity) / (2 * h)
        fd_j = (op.acceleration - om.acceleration) / (2 * h)
        np.testing.assert_allclose(fd_v, o.velocity, atol=1e-7)
        np.testing.assert_allclose(fd_a, o.acceleration, atol=1e-7)
        np.testing.assert_allclose(fd_j, o.jerk, atol=2e-3)   # jerk steps ~1e-3 at ramp ends
        # and jax autodiff of the velocity agrees with the analytic acceleration and jerk
        dv = jax.vmap(jax.grad(lambda s: reference(ref, s).velocity))(t)
        da = jax.vmap(jax.grad(lambda s: reference(ref, s).acceleration))(t)
        np.testing.assert_allclose(dv, o.acceleration, atol=1e-12)
        np.testing.assert_allclose(da, o.jerk, atol=1e-12)


def test_hold_position_for_zero_velocity():
    ref = make_reference(TripParams(v_peak=0.0))
    for f in (ref.t0, ref.t1, ref.t2, ref.t3, ref.k):
        assert np.isfinite(float(f))
    assert float(ref.t3) == float(ref.t0)
    out = reference(ref, jnp.linspace(0.0, 60.0, 601))
    for x in out:
        assert bool(jnp.all(x == 0.0))
    g = jax.grad(lambda v: reference(make_reference(TripParams(v_peak=v)), 10.0).position)(0.0)
    assert np.isfinite(float(g))


def test_vmap_over_v_peak_and_a_peak():
    vs = jnp.array([0.0, 0.5, 1.0, 1.4])
    ans = jnp.array([0.25, 0.1, 0.25, 0.5])
    refs = jax.vmap(lambda v, a: make_reference(TripParams(v_peak=v, a_peak=a)))(vs, ans)
    end = jax.vmap(lambda r: reference(r, r.t3 + 1.0).position)(refs)
    np.testing.assert_allclose(end, [0.0, 30.0, 30.0, 30.0], atol=1e-3)
    t = jnp.linspace(0.0, 100.0, 1001)
    out = jax.jit(jax.vmap(reference, in_axes=(0, None)))(refs, t)
    assert out.velocity.shape == (4, 1001)
    assert bool(jnp.all(jnp.isfinite(out.jerk)))


def test_grad_of_break_points():
    g = jax.grad(lambda a: make_reference(TripParams(a_peak=a)).t3)(0.25)
    # t3 = t0 + T_r + L/v with T_r = c v / a: dt3/da = -c v / a^2
    c = ramp_constants()[3]
    assert np.isfinite(float(g)) and np.isclose(float(g), -c / 0.25**2, rtol=1e-4)
    g2 = jax.grad(lambda v: reference(make_reference(TripParams(v_peak=v)), 20.0).position)(1.0)
    assert np.isfinite(float(g2))


def test_check_reference_rejects_short_stand():
    check_reference(TripParams())                          # default is feasible
    check_reference(TripParams(v_peak=0.0))
    with pytest.raises(ValueError, match=r"trip\.stand_length.*trip\.v_peak.*trip\.a_peak"):
        check_reference(TripParams(v_peak=2.0, a_peak=0.25))
    with pytest.raises(ValueError, match="trip.stand_length"):
        check_reference(TripParams(v_peak=np.array([1.0, 1.0]), a_peak=np.array([0.25, 0.05])))
    # traced fallback: finite, still exactly L, peak acceleration kept, no hold
    with jax.enable_x64(True):
        ref = make_reference(TripParams(v_peak=2.0, a_peak=0.25))
        assert float(ref.v_peak) < 2.0 and float(ref.t2) == float(ref.t1)
        t = jnp.linspace(0.0, float(ref.t3) + 1.0, 100_001)
        out = reference(ref, t)
        assert abs(float(jnp.trapezoid(out.velocity, t)) - 30.0) < 1e-3
        assert np.isclose(float(jnp.max(out.acceleration)), 0.25, rtol=1e-4)
