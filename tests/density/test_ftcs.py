import warnings

import numpy as np
import pytest

from hmapsearch import HospitabilityMap, StabilityError, ZeroMassError, cross, three_roads
from hmapsearch.density import (
    SubstepWarning,
    gaussian_initial,
    plan_step,
    propagate,
    propagate_batch,
)
from hmapsearch.density.reference import propagate_numpy
from hmapsearch.errors import HmapsearchError
from hmapsearch.experiments.checks import CheckError, check_propagator
from hmapsearch.grid import Grid


def point_mass(n, row=None, col=None):
    p = np.zeros((n, n))
    p[n // 2 if row is None else row, n // 2 if col is None else col] = 1.0
    return p


def moments(p, dx=1.0, dy=1.0):
    ny, nx = p.shape
    x = (np.arange(nx) + 0.5) * dx
    y = (np.arange(ny) + 0.5) * dy
    px, py = p.sum(axis=0), p.sum(axis=1)
    mx, my = (px * x).sum(), (py * y).sum()
    return (px * (x - mx) ** 2).sum(), (py * (y - my) ** 2).sum()


@pytest.mark.parametrize(("sigma", "spacing"), [(1.0, (1.0, 1.0)), ((0.6, 1.3), (1.0, 2.0))])
def test_variance_grows_by_sigma2_t(sigma, spacing):
    n, steps, dt = 161, 200, 0.4
    p = point_mass(n)
    q = propagate(p, steps=steps, dt=dt, sigma=sigma, spacing=spacing)
    sx, sy = (sigma, sigma) if np.isscalar(sigma) else sigma
    vx, vy = moments(q, *spacing)
    t = steps * dt
    assert vx == pytest.approx(sx**2 * t, rel=0.01)
    assert vy == pytest.approx(sy**2 * t, rel=0.01)
    assert q.sum() == pytest.approx(1.0, abs=1e-12)


def test_reflecting_box_conserves_mass_for_10000_steps(rng):
    p = rng.random((30, 25))
    p /= p.sum()
    q = propagate(p, steps=10_000, dt=0.45, sigma=1.0)
    assert abs(q.sum() - 1.0) < 1e-12
    assert q.min() >= 0.0
    # it tends to the uniform density
    np.testing.assert_allclose(q, 1.0 / q.size, rtol=1e-6)


def test_absorbing_boundary_loses_mass():
    p = point_mass(11)
    q = propagate(p, steps=200, dt=0.4, sigma=1.0, boundary="absorb")
    assert 0.0 < q.sum() < 0.5
    assert q.min() >= 0.0


def test_input_never_modified(rng):
    p = rng.random((12, 12))
    before = p.copy()
    propagate(p, steps=3, dt=0.2, sigma=1.0, hmap=np.ones((12, 12)))
    np.testing.assert_array_equal(p, before)


def test_zero_steps_returns_copy(rng):
    p = rng.random((5, 5))
    q = propagate(p, steps=0, dt=0.2, sigma=1.0)
    np.testing.assert_array_equal(p, q)
    assert q is not p


def test_binary_road_map_keeps_mass_on_road_every_step():
    h = three_roads(41, 1)
    off = h.values == 0
    p = gaussian_initial(h.grid, h.roads.junction, 1.0, h)
    for _ in range(60):
        p = propagate(p, steps=1, dt=0.5, sigma=1.0, hmap=h)
        assert p[off].sum() == 0.0
        assert p.sum() == pytest.approx(1.0, abs=1e-12)
    # the mass travelled out along all six arms, not only the horizontal road
    x, y = h.grid.centres()
    ang = np.degrees(np.arctan2(y - 20.5, x - 20.5)) % 360
    far = (np.hypot(x - 20.5, y - 20.5) > 5) & ~off
    for arm in h.roads.angles:
        near_arm = far & (np.abs((ang - arm + 180) % 360 - 180) < 15)
        assert p[near_arm].sum() > 1e-5, arm


def test_cross_spreads_symmetrically_along_both_roads():
    h = cross(41, 1)
    p = gaussian_initial(h.grid, h.roads.junction, 1.0, h)
    q = propagate(p, steps=80, dt=0.5, sigma=1.0, hmap=h)
    np.testing.assert_allclose(q, q[::-1, :], atol=1e-15)
    np.testing.assert_allclose(q, q[:, ::-1], atol=1e-15)
    np.testing.assert_allclose(q, q.T, atol=1e-15)
    c = 20
    arm = q[c, c + 5:].sum()
    assert arm > 0.01
    assert q[c + 5:, c].sum() == pytest.approx(arm, rel=1e-12)


def test_unstable_dt_equals_stable_substeps(rng):
    n = 20
    p = rng.random((n, n))
    p /= p.sum()
    h = rng.random((n, n)) + 0.1
    with pytest.warns(SubstepWarning, match="3 equal sub-steps"):
        q = propagate(p, steps=7, dt=1.2, sigma=1.0, hmap=h)
    # by hand: each step as three sub-steps of dt/3, then H once
    r = p.copy()
    for _ in range(7):
        r = propagate(r, steps=3, dt=0.4, sigma=1.0)
        r = r * h / (r * h).sum()
    np.testing.assert_allclose(q, r, rtol=1e-12, atol=1e-15)
    # without a map: an unstable dt is the same as the stable smaller steps
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SubstepWarning)
        a = propagate(p, steps=5, dt=2.0, sigma=1.0)
    b = propagate(p, steps=20, dt=0.5, sigma=1.0, strict=True)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


def test_strict_raises_on_unstable_dt():
    with pytest.raises(StabilityError, match=r"dt=0\.6 is unstable.*1\.2 > 1"):
        propagate(point_mass(9), steps=1, dt=0.6, sigma=1.0, strict=True)


def test_plan_step_keeps_bound():
    plan = plan_step(3.3, (1.0, 2.0), (1.0, 1.0), warn=False)
    assert plan.nsub == 17
    assert 2 * plan.cx + 2 * plan.cy <= 1.0


@pytest.mark.parametrize("boundary", ["reflect", "absorb"])
@pytest.mark.parametrize("shape", [(2, 2), (7, 13), (33, 17)])
def test_numba_matches_numpy_reference(rng, boundary, shape):
    p = rng.random(shape)
    p /= p.sum()
    h = rng.random(shape)
    h[rng.random(shape) < 0.3] = 0.0
    plan = plan_step(0.7, (0.9, 1.1), (1.0, 1.5), warn=False)
    q = propagate(p, steps=25, dt=0.7, sigma=(0.9, 1.1), spacing=(1.0, 1.5), hmap=h,
                  boundary=boundary)
    r = propagate_numpy(p, steps=25, nsub=plan.nsub, cx=plan.cx, cy=plan.cy, h=h,
                        absorbing=boundary == "absorb")
    np.testing.assert_allclose(q, r, rtol=0, atol=1e-12)
    q0 = propagate(p, steps=25, dt=0.7, sigma=(0.9, 1.1), spacing=(1.0, 1.5), boundary=boundary)
    r0 = propagate_numpy(p, steps=25, nsub=plan.nsub, cx=plan.cx, cy=plan.cy,
                         absorbing=boundary == "absorb")
    np.testing.assert_allclose(q0, r0, rtol=0, atol=1e-12)


def test_batch_matches_serial(rng):
    P = rng.random((9, 15, 12))
    P /= P.sum(axis=(1, 2), keepdims=True)
    H = rng.random((9, 15, 12))
    P0 = P.copy()
    shared = propagate_batch(P, steps=30, dt=0.4, sigma=1.0, hmap=H[0])
    each = propagate_batch(P, steps=30, dt=0.4, sigma=1.0, hmap=H)
    plain = propagate_batch(P, steps=30, dt=0.4, sigma=1.0)
    np.testing.assert_array_equal(P, P0)
    for b in range(9):
        np.testing.assert_array_equal(shared[b], propagate(P[b], steps=30, dt=0.4, sigma=1.0,
                                                           hmap=H[0]))
        np.testing.assert_array_equal(each[b], propagate(P[b], steps=30, dt=0.4, sigma=1.0,
                                                         hmap=H[b]))
        np.testing.assert_array_equal(plain[b], propagate(P[b], steps=30, dt=0.4, sigma=1.0))


def test_batch_zero_mass_names_density():
    P = np.zeros((3, 6, 6))
    P[:, 0, 0] = 1.0
    H = np.ones((3, 6, 6))
    H[1, :3, :3] = 0.0
    with pytest.raises(ZeroMassError, match=r"density 1 .* step 1"):
        propagate_batch(P, steps=1, dt=0.1, sigma=1.0, hmap=H)


def test_check_propagator_accepts_ours_and_rejects_broken():
    check_propagator(lambda p, n: propagate(p, steps=n, dt=0.4, sigma=1.0))
    with pytest.raises(CheckError, match="mass not conserved"):
        check_propagator(lambda p, n: propagate(p, steps=n, dt=0.4, sigma=1.0, boundary="absorb"))

    def negative(p, n):
        sign = np.where(np.arange(p.size).reshape(p.shape) % 2 == 0, -1e-3, 1e-3)
        return p + sign

    with pytest.raises(CheckError, match="negative"):
        check_propagator(negative)

    def mutating(p, n):
        p[...] = p[::-1]
        return p.copy()

    with pytest.raises(CheckError, match="modified its input"):
        check_propagator(mutating)

    calls = []

    def flaky(p, n):
        calls.append(n)
        q = p.copy()
        if len(calls) % 2 == 0:
            q = q[::-1].copy()
        return q

    with pytest.raises(CheckError, match="not deterministic"):
        check_propagator(flaky)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"p": np.full((5, 5), np.nan)}, "p must be finite"),
        ({"p": -np.ones((5, 5))}, "p must be >= 0"),
        ({"p": np.ones(5)}, "2-D"),
        ({"hmap": np.ones((4, 5))}, r"hmap has shape \(4, 5\), expected \(5, 5\)"),
        ({"hmap": np.full((5, 5), np.nan)}, "hmap must be finite"),
        ({"hmap": -np.ones((5, 5))}, "hmap must be >= 0"),
        ({"hmap": np.zeros((5, 5))}, "no positive cell"),
        ({"dt": float("nan")}, "dt must be"),
        ({"dt": -1.0}, "dt must be"),
        ({"sigma": 0.0}, "sigma must be"),
        ({"sigma": (1.0,)}, "sigma must be"),
        ({"spacing": (1.0, -1.0)}, "spacing must be"),
        ({"steps": -1}, "steps must be"),
        ({"steps": 1.5}, "steps must be"),
        ({"boundary": "periodic"}, "boundary must be one of"),
    ],
)
def test_bad_input_is_named(kwargs, match):
    args = {"p": np.full((5, 5), 1 / 25), "steps": 2, "dt": 0.2, "sigma": 1.0}
    args.update(kwargs)
    p = args.pop("p")
    with pytest.raises(HmapsearchError, match=match):
        propagate(p, **args)


def test_zero_sum_product_raises():
    p = np.zeros((8, 8))
    p[0, 0] = 1.0
    h = np.zeros((8, 8))
    h[7, 7] = 1.0
    with pytest.raises(ZeroMassError, match="no mass on hospitable cells at step 1"):
        propagate(p, steps=3, dt=0.1, sigma=1.0, hmap=h)


def test_hospitability_map_type_is_validated_and_readonly():
    h = HospitabilityMap(values=np.ones((4, 6)))
    assert h.grid == Grid(nx=6, ny=4)
    with pytest.raises(ValueError, match="read-only"):
        h.values[0, 0] = 2.0
    with pytest.raises(HmapsearchError, match=r"first at \(row 1, col 2\)"):
        bad = np.ones((4, 6))
        bad[1, 2] = np.inf
        HospitabilityMap(values=bad)
    with pytest.raises(HmapsearchError, match=r"shape \(4, 6\), expected \(5, 5\)"):
        HospitabilityMap(values=np.ones((4, 6)), grid=Grid.square(5))


def test_parallel_row_kernel_is_bit_identical_to_serial(rng):
    from hmapsearch.density import kernels

    p = rng.random((300, 257))
    h = rng.random((300, 257))
    a, b = np.empty_like(p), np.empty_like(p)
    sa = kernels.ftcs_step(p, h, a, 0.2, 0.15, 0.7, False, True)
    sb = kernels.ftcs_step_parallel(p, h, b, 0.2, 0.15, 0.7, False, True)
    np.testing.assert_array_equal(a, b)
    assert sa == sb
    # and propagate() on a large map (row-parallel path) equals the NumPy reference
    p /= p.sum()
    q = propagate(p, steps=5, dt=0.4, sigma=1.0, hmap=h)
    r = propagate_numpy(p, steps=5, nsub=1, cx=0.2, cy=0.2, h=h)
    np.testing.assert_allclose(q, r, rtol=0, atol=1e-15)


def test_barrier_walk_conserves_mass_and_spreads_along_a_thin_road():
    c = 40
    road = np.zeros((81, 81))
    road[c] = 1.0  # one straight road, one cell wide
    p = np.zeros(road.shape)
    p[c, c] = 1.0
    q = propagate(p, steps=200, dt=0.5, sigma=1.0, hmap=road, hmap_mode="barrier")
    assert q.sum() == pytest.approx(1.0, abs=1e-12)
    assert q[road == 0].sum() == 0.0
    vx, _ = moments(q)
    assert vx == pytest.approx(1.0 * 200 * 0.5, rel=0.01)  # a plain 1-D diffusion, σ²·t
    h = cross(81, 1)
    q = propagate(p, steps=200, dt=0.5, sigma=1.0, hmap=h, hmap_mode="barrier")
    assert q[h.values == 0].sum() == 0.0
    # while eq. 7 keeps most of the mass near the junction
    m = propagate(p, steps=200, dt=0.5, sigma=1.0, hmap=h)
    near = np.zeros(h.shape, bool)
    near[c - 3:c + 4, c - 3:c + 4] = True
    assert m[near].sum() == pytest.approx(0.78, abs=0.005)  # the docs quote 78 % and 25 %
    assert q[near].sum() == pytest.approx(0.25, abs=0.006)


@pytest.mark.parametrize("boundary", ["reflect", "absorb"])
def test_barrier_kernel_matches_reference_and_reduces_to_ftcs(rng, boundary):
    from hmapsearch.density import kernels
    from hmapsearch.density.reference import barrier_step_numpy, ftcs_step_numpy

    p = rng.random((13, 9))
    w = rng.random((13, 9))
    out = np.empty_like(p)
    kernels.barrier_step(p, w, out, 0.2, 0.3, boundary == "absorb")
    np.testing.assert_allclose(out, barrier_step_numpy(p, w, 0.2, 0.3, boundary == "absorb"),
                               atol=1e-15)
    kernels.barrier_step(p, np.ones_like(p), out, 0.2, 0.3, boundary == "absorb")
    np.testing.assert_allclose(out, ftcs_step_numpy(p, 0.2, 0.3, boundary == "absorb"),
                               atol=1e-15)


def test_barrier_batch_matches_serial(rng):
    P = rng.random((4, 10, 11))
    H = rng.random((10, 11))
    B = propagate_batch(P, steps=12, dt=0.3, sigma=1.0, hmap=H, hmap_mode="barrier")
    for b in range(4):
        np.testing.assert_array_equal(
            B[b], propagate(P[b], steps=12, dt=0.3, sigma=1.0, hmap=H, hmap_mode="barrier"))
    check_propagator(lambda p, n: propagate(p, steps=n, dt=0.4, sigma=1.0, hmap=H[:10, :11]
                                            if p.shape == H.shape else np.ones(p.shape) * 0.5,
                                            hmap_mode="barrier"))
    with pytest.raises(HmapsearchError, match="hmap_mode must be one of"):
        propagate(P[0], steps=1, dt=0.1, sigma=1.0, hmap=H, hmap_mode="soft")


# ---------------------------------------------------------------------------- long runs
@pytest.mark.parametrize("mode", ["multiply", "barrier"])
@pytest.mark.parametrize("boundary", ["reflect", "absorb"])
def test_a_run_in_pieces_gives_the_bits_of_one_piece(monkeypatch, mode, boundary):
    from hmapsearch.density import ftcs

    h = three_roads(40, 2)
    p = gaussian_initial(h.grid, h.roads.junction, 2.0, h)
    P = np.stack([p, np.roll(p, 3, axis=1)])
    kw = {"steps": 9, "dt": 2.3, "sigma": 1.0, "hmap": h, "boundary": boundary,
          "hmap_mode": mode}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SubstepWarning)
        monkeypatch.setattr(ftcs, "CHUNK_CELL_UPDATES", 10**12)  # one piece
        one, batch = propagate(p, **kw), propagate_batch(P, **kw)
        for pieces in (1, 3, 5):  # sub-steps per piece: odd and even counts, across steps
            monkeypatch.setattr(ftcs, "CHUNK_CELL_UPDATES", pieces * p.size)
            assert propagate(p, **kw).tobytes() == one.tobytes()
            assert propagate_batch(P, **kw).tobytes() == batch.tobytes()


def test_a_long_propagation_sees_ctrl_c_between_its_pieces(monkeypatch):
    # a compiled loop does not see signals: the propagation runs in pieces of about 0.1 s and
    # Python raises KeyboardInterrupt between them, long before the run would end
    import signal

    from hmapsearch.density import ftcs

    calls = []
    real = ftcs.kernels.propagate_substeps

    def piece(*args):
        out = real(*args)
        calls.append(args[4] - args[3])
        signal.raise_signal(signal.SIGINT)  # Ctrl-C while the first piece runs
        return out

    monkeypatch.setattr(ftcs.kernels, "propagate_substeps", piece)
    p = point_mass(64)
    steps = 40 * ftcs.CHUNK_CELL_UPDATES // p.size  # 40 pieces
    # Ctrl-C's own handler, also when the suite was started with SIGINT ignored (a job put in
    # the background by a shell that is not interactive inherits that)
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            propagate(p, steps=steps, dt=0.4, sigma=1.0)
    finally:
        signal.signal(signal.SIGINT, old)
    assert len(calls) == 1 and calls[0] * 40 == steps


@pytest.mark.parametrize("steps", [10**20, 10**9])
def test_a_propagation_beyond_the_work_limit_is_refused_before_it_starts(steps):
    with pytest.raises(HmapsearchError, match=rf"propagate\(steps={steps}\) .*: {steps} step\(s\) "
                       r"of 1 sub-step\(s\) on 56 x 56 cells: .* cell updates, about .* of "
                       r"computing, more than the limit of 1e\+11: take fewer steps"):
        propagate(point_mass(56), steps=steps, dt=0.4, sigma=1.0)
    with pytest.raises(HmapsearchError, match=r"propagate_batch\(steps="):
        propagate_batch(np.stack([point_mass(56)] * 2), steps=steps, dt=0.4, sigma=1.0)
