"""Cooperative DMPs, Eqs. (14)-(21): force signs, leader-follower, measured force, bad input."""

import numpy as np
import pytest

from coupled_dmp.controllers.cooperative import CooperativeDMPs
from coupled_dmp.controllers.dmp import DMP, minimum_jerk

DT = 0.001
DURATION = 5.0


def make_dmp(start, goal, duration=DURATION, n_kernels=20):
    t = np.arange(0.0, duration + DT / 2, DT)
    return DMP(np.size(start), n_kernels=n_kernels).fit(t, *minimum_jerk(start, goal, duration, t))


@pytest.fixture
def pair():
    """DMP 1 rises 1.0 -> 1.4 m, DMP 2 stays at 1.0 m; the spring wants them together."""
    return make_dmp(1.0, 1.4), make_dmp(1.0, 1.0)


def run(cooperative, n_steps, **step_arguments):
    cooperative.reset()
    samples = [cooperative.step(DT, **step_arguments) for _ in range(n_steps)]
    return np.array([s[0] for s in samples]), np.array([s[2] for s in samples])


def run_alone(dmp, n_steps):
    dmp.reset()
    return np.array([dmp.step(DT)[0] for _ in range(n_steps)])


def test_virtual_force_signs(pair):
    cooperative = CooperativeDMPs(*pair, stiffness=100.0, desired_distance=0.2, c=0.5)
    # At the start y1 - y2 = 0 < d_d: the spring pushes DMP 1 up and DMP 2 down.
    np.testing.assert_allclose(cooperative.virtual_force(), [100.0 * 0.2])
    y1, _, y2, _ = cooperative.step(DT)
    np.testing.assert_allclose(cooperative.force, [20.0])
    np.testing.assert_allclose(cooperative.error, [20.0])
    np.testing.assert_allclose(cooperative.coupling, [0.5 * 20.0])  # C = c F12 (Eq. 18)
    assert y1[0] > pair[0].y0[0] and y2[0] < pair[1].y0[0]
    assert cooperative.x == pair[0].x  # exact: the pair's phase is DMP 1's
    # Stretched beyond d_d: the force reverses.
    far = CooperativeDMPs(make_dmp(1.5, 1.5), make_dmp(1.0, 1.0), 100.0, 0.2)
    assert far.virtual_force()[0] == pytest.approx(100.0 * (0.2 - 0.5))


def test_leader_keeps_its_uncoupled_path_exactly(pair):
    n_steps = int(6.0 / DT)
    for c2 in (0.0, 1.0):
        cooperative = CooperativeDMPs(*pair, 500.0, 0.0, c=0.5, c2=c2, leader_follower=(0.0, 1.0))
        leader, follower = run(cooperative, n_steps)
        # Exact: lf = 0 makes the leader's coupling exactly 0.0, and adding 0.0 changes no bit.
        np.testing.assert_array_equal(leader, run_alone(pair[0], n_steps))
        alone = run_alone(pair[1], n_steps)
        assert follower[-1, 0] > alone[-1, 0] + 0.3  # the follower is pulled up to the leader
        assert abs(leader[-1, 0] - follower[-1, 0]) < 0.02


def test_both_adapt_and_move_towards_each_other(pair):
    n_steps = int(6.0 / DT)
    cooperative = CooperativeDMPs(*pair, 500.0, 0.0, c=0.5, leader_follower=(1.0, 1.0))
    y1, y2 = run(cooperative, n_steps)
    alone_1, alone_2 = run_alone(pair[0], n_steps), run_alone(pair[1], n_steps)
    # Once DMP 1 has started to rise (in its first 0.1 s it dips by 25 um), each is pulled
    # towards the other: DMP 1 stays below its own path, DMP 2 above its own.
    moving = slice(int(0.5 / DT), None)
    assert np.all(y1[moving] < alone_1[moving]) and np.all(y2[moving] > alone_2[moving])
    assert np.all(np.abs(y1 - y2)[moving] < np.abs(alone_1 - alone_2)[moving])
    # Symmetric gains: the pair settles around the mean of the two goals.
    assert (y1[-1, 0] + y2[-1, 0]) / 2 == pytest.approx(1.2, abs=1e-3)
    assert abs(y1[-1, 0] - y2[-1, 0]) < 0.05


def test_derivative_term_adds_damping_without_moving_the_equilibrium(pair):
    n_steps = int(6.0 / DT)
    plain = run(CooperativeDMPs(*pair, 500.0, 0.0, c=0.5), n_steps)
    damped = run(CooperativeDMPs(*pair, 500.0, 0.0, c=0.5, c2=1.0), n_steps)
    np.testing.assert_allclose(damped[0][-1], plain[0][-1], atol=1e-3)
    assert not np.allclose(damped[0], plain[0])


def test_desired_force_and_learned_coupling_enter_c(pair):
    cooperative = CooperativeDMPs(*pair, 100.0, 0.2, c=0.5, desired_force=20.0)
    cooperative.step(DT)
    np.testing.assert_allclose(cooperative.error, [0.0])  # e = F12 - F_d
    np.testing.assert_allclose(cooperative.coupling, [0.0])
    cooperative.reset()
    cooperative.step(DT, learned_coupling=0.25)
    np.testing.assert_allclose(cooperative.coupling, [0.25])


def test_measured_force_replaces_the_virtual_spring(pair):
    n_steps = 2000
    cooperative = CooperativeDMPs(*pair, 1000.0, 0.5, c=0.5)
    y1, y2 = run(cooperative, n_steps, measured_force=0.0)
    # Exact: a measured force of 0 gives a coupling of exactly 0.0, which changes no bit.
    np.testing.assert_array_equal(y1, run_alone(pair[0], n_steps))
    np.testing.assert_array_equal(y2, run_alone(pair[1], n_steps))
    y1, y2 = run(cooperative, n_steps, measured_force=2.0)
    np.testing.assert_allclose(cooperative.force, [2.0])
    np.testing.assert_allclose(cooperative.coupling, [1.0])
    assert y1[-1, 0] > run_alone(pair[0], n_steps)[-1, 0]
    assert y2[-1, 0] < run_alone(pair[1], n_steps)[-1, 0]


def test_uncoupled_axes_run_as_if_alone():
    n_steps = 3000
    dmp_1 = make_dmp([1.0, 0.0], [1.4, 0.3])
    dmp_2 = make_dmp([1.0, 0.0], [1.0, 0.0])
    cooperative = CooperativeDMPs(
        dmp_1, dmp_2, 500.0, 0.0, coupled_axes=np.array([True, False])
    )
    y1, y2 = run(cooperative, n_steps)
    # Exact: an uncoupled axis gets a coupling of exactly 0.0, so it runs as alone bit for bit.
    np.testing.assert_array_equal(cooperative.coupling[1], 0.0)
    np.testing.assert_array_equal(y1[:, 1], run_alone(dmp_1, n_steps)[:, 1])
    assert y1[-1, 0] < run_alone(dmp_1, n_steps)[-1, 0]


@pytest.mark.parametrize("leader_follower", [(-0.1, 1.0), (0.0, 1.5), (np.nan, 1.0), (1.0,)])
def test_bad_leader_follower_raises(pair, leader_follower):
    with pytest.raises(ValueError, match=r"^leader_follower"):
        CooperativeDMPs(*pair, 100.0, 0.0, leader_follower=leader_follower)


def test_bad_gain_and_stiffness_raise(pair):
    with pytest.raises(ValueError, match=r"^c must be >= 0.*Eq\. \(15\).*unstable"):
        CooperativeDMPs(*pair, 100.0, 0.0, c=-0.5)
    with pytest.raises(ValueError, match=r"^c must be finite"):
        CooperativeDMPs(*pair, 100.0, 0.0, c=np.inf)
    with pytest.raises(ValueError, match=r"^c2 must be >= 0"):
        CooperativeDMPs(*pair, 100.0, 0.0, c2=-1.0)
    with pytest.raises(ValueError, match=r"^stiffness must be >= 0"):
        CooperativeDMPs(*pair, -100.0, 0.0)
    with pytest.raises(ValueError, match=r"^desired_distance must have shape"):
        CooperativeDMPs(*pair, 100.0, [0.0, 0.1])


def test_mismatched_dmps_raise(pair):
    with pytest.raises(ValueError, match=r"^dmp_1 and dmp_2 must share tau"):
        CooperativeDMPs(pair[0], make_dmp(1.0, 1.0, duration=4.0), 100.0, 0.0)
    other_phase = make_dmp(1.0, 1.0)
    other_phase.alpha_x = 3.0
    with pytest.raises(ValueError, match=r"^dmp_1 and dmp_2 must share alpha_x"):
        CooperativeDMPs(pair[0], other_phase, 100.0, 0.0)
    with pytest.raises(ValueError, match=r"n_dofs"):
        CooperativeDMPs(pair[0], make_dmp([1.0, 1.0], [1.0, 1.0]), 100.0, 0.0)
    with pytest.raises(ValueError, match=r"^dmp_2 must be a DMP"):
        CooperativeDMPs(pair[0], "dmp", 100.0, 0.0)
    with pytest.raises(ValueError, match=r"^coupled_axes must be a boolean array"):
        CooperativeDMPs(*pair, 100.0, 0.0, coupled_axes=[1])
    cooperative = CooperativeDMPs(*pair, 100.0, 0.0)
    pair[1].tau = 2 * DURATION
    with pytest.raises(ValueError, match=r"share tau"):
        cooperative.step(DT)


def test_bad_step_input_raises(pair):
    cooperative = CooperativeDMPs(*pair, 100.0, 0.0)
    with pytest.raises(ValueError, match=r"^dt must be > 0"):
        cooperative.step(0.0)
    with pytest.raises(ValueError, match=r"^measured_force must be finite"):
        cooperative.step(DT, measured_force=np.nan)
    with pytest.raises(ValueError, match=r"^learned_coupling must have shape"):
        cooperative.step(DT, learned_coupling=np.zeros(2))
    assert pair[0].t == 0.0  # nothing ran
