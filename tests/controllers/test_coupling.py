"""Coupling terms: external limit (Fig. 1), force coupling levels (Fig. 2), obstacle avoidance."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from coupled_dmp.controllers.coupling import (
    FORCE_COUPLING_LEVELS,
    ExternalLimit,
    ForceCoupling,
    ObstacleAvoidance,
    virtual_environment_force,
)
from coupled_dmp.controllers.dmp import DMP, minimum_jerk

DT = 0.001


@pytest.fixture(scope="module")
def descent():
    """The Fig. 1 / Fig. 2 primitive: 1.3 m -> 0.9 m in 5 s."""
    t = np.arange(0.0, 5.0 + DT / 2, DT)
    return DMP(1, n_kernels=30).fit(t, *minimum_jerk(1.3, 0.9, 5.0, t))


# ---------------------------------------------------------------------- external limit
def test_external_limit_matches_eq_8_and_repels_from_either_side():
    limit = ExternalLimit([0.9, 0.0], gamma=1e5)
    h = limit(np.array([1.0, -0.1]))
    np.testing.assert_allclose(h, [1.0 / (1e5 * 0.1**3), -1.0 / (1e5 * 0.1**3)])
    assert h[0] > 0.0 > h[1]


def test_external_limit_is_capped_at_and_near_the_limit():
    limit = ExternalLimit(0.9, gamma=1e5, max_coupling=50.0)
    # Exact: at and near the limit the term is clipped to the constant cap.
    np.testing.assert_array_equal(limit(0.9), [50.0])
    np.testing.assert_array_equal(limit(0.9 + 1e-9), [50.0])
    np.testing.assert_array_equal(limit(0.9 - 1e-9), [-50.0])
    assert np.all(np.isfinite(ExternalLimit(0.9)(0.9)))


def test_fig1_external_limit_stops_short_of_the_limit(descent):
    limit = ExternalLimit(0.9, gamma=1e5)
    descent.reset()
    positions = []
    for _ in range(int(8.0 / DT)):
        y, _, _ = descent.step(DT, velocity_coupling=limit(descent.y))
        positions.append(y[0])
    positions = np.array(positions)
    assert positions.min() > 0.9
    # Rest where bz (y - yL) = 1 / (gamma (y - yL)^3): (gamma bz)^(-1/4) = 3.0 cm above the limit.
    rest = 0.9 + (1e5 * descent.beta_z) ** -0.25
    assert positions[-1] == pytest.approx(rest, abs=1e-3)
    assert positions[-1] - 0.9 > 0.02


def test_external_limit_bad_input():
    with pytest.raises(ValueError, match=r"^gamma must"):
        ExternalLimit(0.9, gamma=0.0)
    with pytest.raises(ValueError, match=r"^limit must be finite"):
        ExternalLimit(np.nan)
    with pytest.raises(ValueError, match=r"^y must have shape"):
        ExternalLimit([0.9, 1.0])(np.zeros(3))


# ---------------------------------------------------------------------- virtual surface
def test_virtual_force_pushes_back_towards_the_free_side():
    # Exact zeros out of contact: the depth is max(..., 0.0).
    assert virtual_environment_force(1.02, 1.0, 1000.0) == 0.0
    assert virtual_environment_force(0.99, 1.0, 1000.0) == pytest.approx(10.0)
    assert virtual_environment_force(0.99, 1.0, 1000.0, free_side="below") == 0.0
    assert virtual_environment_force(1.01, 1.0, 1000.0, free_side="below") == pytest.approx(-10.0)
    forces = virtual_environment_force(np.array([0.9, 1.1]), 1.0, [1000.0, 10.0])
    np.testing.assert_allclose(forces, [100.0, 0.0])


def test_virtual_force_bad_input():
    with pytest.raises(ValueError, match=r"^stiffness must be >= 0"):
        virtual_environment_force(0.9, 1.0, -1.0)
    with pytest.raises(ValueError, match=r"^free_side must be one of"):
        virtual_environment_force(0.9, 1.0, 1.0, free_side="up")
    with pytest.raises(ValueError, match=r"^y must be finite"):
        virtual_environment_force(np.nan, 1.0, 1.0)


# ---------------------------------------------------------------------- force coupling
def test_force_coupling_levels():
    velocity = ForceCoupling(0.5, level="velocity", n_dofs=2)
    c_v, c_a = velocity([2.0, 4.0], DT)
    np.testing.assert_allclose(c_v, [1.0, 2.0])
    np.testing.assert_array_equal(c_a, [0.0, 0.0])  # exact: this level sets C_a to zeros

    acceleration = ForceCoupling(0.5, c2=30.0, level="acceleration")
    c_v, c_a = acceleration(2.0, DT)
    np.testing.assert_array_equal(c_v, [0.0])  # exact: this level sets C_v to zeros
    np.testing.assert_allclose(c_a, [1.0])

    both = ForceCoupling(0.5, c2=30.0)
    assert both.level == "velocity_acceleration"
    c_v, c_a = both(2.0, DT)
    np.testing.assert_allclose(c_v, [1.0])
    np.testing.assert_array_equal(c_a, [0.0])  # exact: no derivative on the first call
    c_v, c_a = both(3.0, DT)
    np.testing.assert_allclose(c_v, [1.5])
    np.testing.assert_allclose(c_a, [30.0 * 0.5 / DT])
    np.testing.assert_allclose(both.coupling, [1.5])
    both.reset()
    _, c_a = both(10.0, DT)
    np.testing.assert_array_equal(c_a, [0.0])  # exact: none after a reset either


def test_force_coupling_bad_input():
    with pytest.raises(ValueError, match=r"level must be one of .*velocity_acceleration"):
        ForceCoupling(0.5, level="position")
    for level in FORCE_COUPLING_LEVELS:
        ForceCoupling(0.5, level=level)
    with pytest.raises(ValueError, match=r"^c must be >= 0"):
        ForceCoupling(-0.5)
    with pytest.raises(ValueError, match=r"^c2 must be >= 0"):
        ForceCoupling(0.5, c2=-1.0)
    with pytest.raises(ValueError, match=r"^n_dofs must"):
        ForceCoupling(0.5, n_dofs=0)
    coupling = ForceCoupling(0.5, n_dofs=2)
    with pytest.raises(ValueError, match=r"^force must have shape"):
        coupling(np.zeros(3), DT)
    with pytest.raises(ValueError, match=r"^force must be finite"):
        coupling([0.0, np.nan], DT)
    with pytest.raises(ValueError, match=r"^dt must be > 0"):
        coupling([0.0, 0.0], 0.0)


def run_against_surface(dmp, coupling, duration=8.0, surface=1.0, stiffness=1000.0):
    dmp.reset()
    coupling.reset()
    positions, forces = [], []
    for _ in range(int(duration / DT)):
        force = virtual_environment_force(dmp.y[0], surface, stiffness)
        c_v, c_a = coupling(force, DT)
        y, _, _ = dmp.step(DT, c_v, c_a)
        positions.append(y[0])
        forces.append(force)
    return np.array(positions), np.array(forces)


def test_fig2_velocity_and_acceleration_levels_damp_the_force_overshoot(descent):
    c = 0.5
    y_v, f_v = run_against_surface(descent, ForceCoupling(c, level="velocity"))
    y_va, f_va = run_against_surface(descent, ForceCoupling(c, c2=30.0))
    y_a, f_a = run_against_surface(descent, ForceCoupling(c, level="acceleration"))
    # Contact happens, and every variant settles against the surface at a force > 0.
    for forces in (f_v, f_va, f_a):
        assert forces[-1] > 0.0
    overshoot_v = f_v.max() - f_v[-1]
    overshoot_va = f_va.max() - f_va[-1]
    assert overshoot_v > 0.01
    assert overshoot_va < 0.1 * overshoot_v
    # Acceleration-only coupling has no velocity-level push-back: it penetrates far deeper.
    depth_v, depth_va, depth_a = (1.0 - y.min() for y in (y_v, y_va, y_a))
    assert depth_a > 10 * max(depth_v, depth_va)
    assert depth_v < 5e-3


# ---------------------------------------------------------------------- obstacle avoidance
def reference_term(y, yd, obstacle, gamma=1000.0, beta=20.0 / math.pi):
    """Hoffmann et al.'s term written out with an explicit 90-degree rotation."""
    offset = obstacle - y
    axis = np.cross(offset, yd)
    phi = math.acos(offset @ yd / (np.linalg.norm(offset) * np.linalg.norm(yd)))
    rotation = Rotation.from_rotvec(axis / np.linalg.norm(axis) * math.pi / 2).as_matrix()
    return gamma * rotation @ yd * phi * math.exp(-beta * phi)


def test_obstacle_term_matches_the_rotation_formula_and_sums_over_obstacles():
    rng = np.random.default_rng(7)
    obstacles = rng.normal(size=(3, 3))
    avoidance = ObstacleAvoidance(obstacles)
    for _ in range(5):
        y, yd = rng.normal(size=3), rng.normal(size=3)
        expected = sum(reference_term(y, yd, obstacle) for obstacle in obstacles)
        np.testing.assert_allclose(avoidance(y, yd), expected, rtol=1e-10, atol=1e-10)
        term = ObstacleAvoidance(obstacles[0])(y, yd)
        assert abs(term @ yd) < 1e-9 * np.linalg.norm(term) * np.linalg.norm(yd)  # perpendicular
        assert term @ (obstacles[0] - y) <= 1e-12  # away from the obstacle


def test_obstacle_distance_decay_scales_each_term():
    y, yd, obstacle = np.zeros(3), np.array([0.1, 0.0, 1.0]), np.array([0.0, 0.0, 0.5])
    plain = ObstacleAvoidance(obstacle)(y, yd)
    decayed = ObstacleAvoidance(obstacle, distance_decay=4.0)(y, yd)
    np.testing.assert_allclose(decayed, plain * math.exp(-4.0 * 0.5))


def test_obstacle_distances_replace_the_decay_distance_only():
    y, yd = np.zeros(3), np.array([0.1, 0.0, 1.0])
    obstacles = np.array([[0.0, 0.0, 0.5], [0.3, 0.0, 0.4]])
    avoidance = ObstacleAvoidance(obstacles, distance_decay=4.0)
    own = np.linalg.norm(obstacles - y, axis=1)
    # Given their own distances the term is the plain one (the same arithmetic to round-off).
    np.testing.assert_allclose(avoidance(y, yd, own), avoidance(y, yd), rtol=1e-14)
    # A nearer geometry scales each obstacle's term by exp(decay * (|a| - d)); direction kept.
    near = np.array([0.1, 0.5])
    single = [ObstacleAvoidance(o, distance_decay=4.0)(y, yd) for o in obstacles]
    expected = sum(term * math.exp(4.0 * (d_own - d_near))
                   for term, d_own, d_near in zip(single, own, near))
    np.testing.assert_allclose(avoidance(y, yd, near), expected, rtol=1e-12)
    # A centre inside the geometry (negative) counts as touching it (0), not nearer still.
    np.testing.assert_allclose(avoidance(y, yd, [-0.02, 0.5]), avoidance(y, yd, [0.0, 0.5]))
    with pytest.raises(ValueError, match=r"^distances must have shape \(2\), got shape \(1,\)"):
        avoidance(y, yd, [0.1])


def test_obstacle_term_is_zero_when_moving_away_and_finite_at_rest():
    avoidance = ObstacleAvoidance([[0.0, 0.0, 0.5]], gamma=1000.0)
    y = np.zeros(3)
    for yd in ([0.0, 0.0, -1.0], [0.3, 0.2, -1.0], [1.0, 0.0, -1.0]):  # 180, 158, 135 deg
        speed = np.linalg.norm(yd)
        assert np.linalg.norm(avoidance(y, np.array(yd))) < 1e-5 * 1000.0 * speed
    # Exact zeros below: the guards return zeros (too slow, at the centre, heading straight at it).
    for yd in (np.zeros(3), np.full(3, 1e-300)):
        np.testing.assert_array_equal(avoidance(y, yd), np.zeros(3))
    # At the obstacle centre and heading straight at it: zero, no NaN.
    np.testing.assert_array_equal(avoidance(np.array([0.0, 0.0, 0.5]), np.ones(3)), 0.0)
    np.testing.assert_array_equal(avoidance(y, np.array([0.0, 0.0, 1.0])), 0.0)


def test_obstacle_collinear_case_uses_the_documented_axis():
    # Moving straight away along +z: the axis is unit(v x e_x) = +y, the term points along +x.
    avoidance = ObstacleAvoidance([[0.0, 0.0, -0.5]])
    term = avoidance(np.zeros(3), np.array([0.0, 0.0, 2.0]))
    assert term[0] > 0.0
    np.testing.assert_allclose(term[1:], 0.0, atol=1e-300)
    assert term[0] == pytest.approx(1000.0 * 2.0 * math.pi * math.exp(-20.0))


def test_obstacle_avoidance_steers_a_dmp_around_a_sphere():
    t = np.arange(0.0, 5.0 + DT / 2, DT)
    goal = np.array([0.0, 0.0, 1.0])
    dmp = DMP(3, n_kernels=30).fit(t, *minimum_jerk(np.zeros(3), goal, 5.0, t))
    centre, radius = np.array([0.02, 0.0, 0.5]), 0.03
    runs = {}
    for gamma in (0.0, 1000.0):
        avoidance = ObstacleAvoidance(centre, gamma=gamma)
        dmp.reset()
        yd = np.zeros(3)
        path = []
        for _ in range(int(7.0 / DT)):
            y, yd, _ = dmp.step(DT, acceleration_coupling=avoidance(dmp.y, yd))
            path.append(y)
        runs[gamma] = np.array(path)
    clearance = {g: np.linalg.norm(p - centre, axis=1).min() for g, p in runs.items()}
    assert clearance[0.0] < radius  # the unmodified path goes through the sphere
    assert clearance[1000.0] > radius  # the steered one goes around it
    assert runs[1000.0][:, 0].min() < -radius / 2  # on the far side from the centre's offset
    np.testing.assert_allclose(runs[1000.0][-1], goal, atol=1e-3)


def test_obstacle_avoidance_bad_input():
    with pytest.raises(ValueError, match=r"^obstacles must have shape \(any, 3\)"):
        ObstacleAvoidance(np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"^obstacles must be finite"):
        ObstacleAvoidance([np.nan, 0.0, 0.0])
    for name in ("gamma", "beta", "distance_decay"):
        with pytest.raises(ValueError, match=rf"^{name} must be >= 0"):
            ObstacleAvoidance(np.zeros(3), **{name: -1.0})
    avoidance = ObstacleAvoidance(np.zeros(3))
    with pytest.raises(ValueError, match=r"^yd must have shape"):
        avoidance(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match=r"^y must be finite"):
        avoidance(np.array([np.nan, 0.0, 0.0]), np.ones(3))
