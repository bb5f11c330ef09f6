"""curlsculpt.core.flow.effects: the twist / bend / rotate fields and their exact flows."""
import numpy as np
import pytest

from curlsculpt.core.flow.effects import EFFECTS, Effect

RNG = np.random.default_rng(3)
POINTS = RNG.uniform(-0.8, 0.8, (200, 3))


def _effects():
    axis = (0.3, -0.2, 1.0)
    pivot = (0.1, 0.05, -0.1)
    out = [Effect(kind, axis, pivot, rate=0.7) for kind in EFFECTS]
    out += [Effect(kind, axis, pivot, rate=0.7, lo=-0.2, hi=0.3, ramp=0.25) for kind in EFFECTS]
    return out


def _jacobian(fn, x, h=1e-5):
    """(k, 3, 3): d fn_i / d x_j by central differences."""
    jac = np.empty((len(x), 3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        jac[:, :, j] = (fn(x + e) - fn(x - e)) / (2 * h)
    return jac


@pytest.mark.parametrize("effect", _effects(), ids=lambda e: f"{e.kind}-{'window' if np.isfinite(e.lo) else 'whole'}")
def test_velocity_is_the_curl_of_the_windowed_potential_and_divergence_free(effect):
    J = _jacobian(effect.potential, POINTS)
    curl = np.stack([J[:, 2, 1] - J[:, 1, 2], J[:, 0, 2] - J[:, 2, 0], J[:, 1, 0] - J[:, 0, 1]], axis=1)
    v = effect.velocity(POINTS)
    assert np.abs(v).max() > 0.1
    np.testing.assert_allclose(curl, v, atol=1e-8)
    div = np.trace(_jacobian(effect.velocity, POINTS), axis1=1, axis2=2)
    assert np.abs(div).max() < 1e-8


def _plain_flow(effect, x, t):
    """The flow by numpy: each point turned by ``t w(x)`` about the axis (Rodrigues)."""
    a, o = np.asarray(effect.axis), np.asarray(effect.pivot)
    theta = t * effect.angular_speed(x)
    r = x - o
    along = (r @ a)[:, None] * a
    perp = r - along
    return o + along + np.cos(theta)[:, None] * perp + np.sin(theta)[:, None] * np.cross(a, perp)


@pytest.mark.parametrize("effect", _effects(), ids=lambda e: f"{e.kind}-{'window' if np.isfinite(e.lo) else 'whole'}")
def test_the_flow_kernel_matches_a_plain_rodrigues_rotation(effect):
    for t in (-1.7, 0.3, 2.5):
        np.testing.assert_allclose(effect.flow(POINTS, t), _plain_flow(effect, POINTS, t), atol=1e-13, rtol=0)


@pytest.mark.parametrize("effect", _effects(), ids=lambda e: f"{e.kind}-{'window' if np.isfinite(e.lo) else 'whole'}")
def test_flow_is_the_path_of_the_velocity_and_a_group(effect):
    h = 1e-5
    dxdt = (effect.flow(POINTS, h) - effect.flow(POINTS, -h)) / (2 * h)
    np.testing.assert_allclose(dxdt, effect.velocity(POINTS), atol=1e-8)
    x1 = effect.flow(POINTS, 0.8)
    np.testing.assert_allclose(effect.flow(x1, 1.3), effect.flow(POINTS, 2.1), atol=1e-12)
    np.testing.assert_allclose(effect.flow(x1, -0.8), POINTS, atol=1e-12)
    # a rotation about the axis: distance to the axis and axial coordinate kept
    a = np.asarray(effect.axis)
    r0, r1 = POINTS - effect.pivot, x1 - effect.pivot
    np.testing.assert_allclose(r1 @ a, r0 @ a, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(r1, axis=1), np.linalg.norm(r0, axis=1), atol=1e-12)


def test_window_is_one_inside_zero_outside_and_smooth():
    e = Effect("twist", (0, 0, 1), (0, 0, 0), rate=1.0, lo=0.0, hi=1.0, ramp=0.5)
    s = np.array([-0.6, -0.5, -0.25, 0.0, 0.5, 1.0, 1.25, 1.5, 2.0])
    np.testing.assert_allclose(e.window(s), [0, 0, 0.5, 1, 1, 1, 0.5, 0, 0], atol=1e-12)
    outside = np.array([[0.3, 0.2, -0.7], [0.3, 0.2, 1.6]])
    np.testing.assert_array_equal(e.flow(outside, 5.0), outside)


def test_bad_effects_are_refused():
    with pytest.raises(ValueError, match="kind"):
        Effect("shear", (0, 0, 1), (0, 0, 0), 1.0)
    with pytest.raises(ValueError, match="axis"):
        Effect("twist", (0, 0, 0), (0, 0, 0), 1.0)
    with pytest.raises(ValueError, match="pivot"):
        Effect("twist", (0, 0, 1), (0, np.nan, 0), 1.0)
    with pytest.raises(ValueError, match="lo < hi"):
        Effect("twist", (0, 0, 1), (0, 0, 0), 1.0, lo=1.0, hi=0.0, ramp=0.1)
    with pytest.raises(ValueError, match="ramp"):
        Effect("twist", (0, 0, 1), (0, 0, 0), 1.0, lo=0.0)


def test_the_flow_kernels_sincos_is_libms_to_two_units_in_the_last_place():
    from curlsculpt.core.flow.effect_flow_kernels import _SINCOS_REDUCED_MAX, sincos

    x = np.concatenate([np.linspace(-7.0, 7.0, 20001), RNG.uniform(-1e4, 1e4, 20000), [0.0, -0.0, np.pi / 4],
                        RNG.uniform(_SINCOS_REDUCED_MAX, 1e7, 100)])   # the last: libm's own
    s, c = sincos(x)
    assert np.abs(s - np.sin(x)).max() <= 2.3e-16 and np.abs(c - np.cos(x)).max() <= 2.3e-16
    assert np.all(s[x == 0] == 0.0) and np.all(c[x == 0] == 1.0)          # exactly: an unturned point stays


def test_a_float32_rate_turns_by_its_own_value_times_t_not_a_float32_product():
    """Regression: the kernels got ``t * rate`` as numpy made it, a float32 for a float32 rate (0.3 for
    t = 3 and rate float32(0.1), 1e-8 rad off ``angular_speed * t``, and a second compile of the kernel)."""
    e32 = Effect("twist", (0, 0, 1), (0, 0, 0), np.float32(0.1))
    e64 = Effect("twist", (0, 0, 1), (0, 0, 0), float(np.float32(0.1)))
    assert type(e32.kernel_args(3.0)[-1]) is float
    np.testing.assert_array_equal(e32.flow(POINTS, 3.0), e64.flow(POINTS, 3.0))


def test_flow_rows_beyond_the_reduced_range_equal_the_single_row_flow():
    from curlsculpt.core.flow import effect_flow_kernels as k

    e = Effect("twist", (0.3, -0.2, 1.0), (0.1, 0.05, -0.1), rate=0.7)
    for t in (2.0, 3e5 / 0.7):                 # the second turns some points past the reduced range
        args = e.kernel_args(t)
        V = np.empty_like(POINTS)
        moving = np.zeros(len(POINTS), np.uint8)
        assert k.flow_rows(POINTS, V, len(POINTS), moving, args) == np.count_nonzero(e.angular_speed(POINTS))
        np.testing.assert_array_equal(V, e.flow(POINTS, t))
        np.testing.assert_allclose(V, _plain_flow(e, POINTS, t), atol=1e-9 * max(1.0, abs(t)), rtol=0)
