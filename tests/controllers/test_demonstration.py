"""Recorded demonstrations: files, preparation, the map onto a new start and goal, and fits to
one and to several demonstrations (the LASA handwriting strokes of tests/data/lasa)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from coupled_dmp.controllers.demonstration import (
    DemonstrationError,
    checked_demonstration,
    fit_demonstrations,
    load_demonstration,
    moved_demonstration,
    position_spread,
    prepare_demonstration,
    similarity_map,
    write_demonstration_csv,
)
from coupled_dmp.controllers.orientation import (
    quaternion_exp,
    quaternion_multiply,
    rotation_vector_between,
)

LASA = Path(__file__).resolve().parents[1] / "data" / "lasa"
SSHAPES = [LASA / f"lasa_sshape_{index}.csv" for index in range(3)]
PERIOD_S = 0.005
START = np.array([0.6, 0.4, 1.0])


def _prepared(path: Path, duration_s: float = 6.0, smoothing_s: float = 0.1):
    recorded = load_demonstration(path)
    scaled = checked_demonstration(recorded.t * duration_s / recorded.duration_s,
                                   recorded.position, recorded.orientation, recorded.source)
    return prepare_demonstration(scaled, PERIOD_S, smoothing_s)


def _moved(prepared, start=START, goal=None):
    goal = start + prepared.goal - prepared.start if goal is None else goal
    mapping = similarity_map(prepared.start, prepared.goal, start, goal, 0.01)
    return moved_demonstration(prepared, mapping, prepared.duration_s), mapping


def _rollout_error(dmp, target) -> np.ndarray:
    """Distance (m) between the DMP's run and ``target``'s positions, sample by sample, the DMP
    started as the recording starts (its first position and velocity: some of the LASA strokes
    start with the pen already moving)."""
    dmp.reset(target.position[0], target.velocity[0])
    error = [0.0]
    for index in range(1, len(target.t)):
        y, _, _ = dmp.step(target.t[index] - target.t[index - 1])
        error.append(float(np.linalg.norm(y - target.position[index])))
    return np.array(error)


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


@pytest.mark.parametrize("name", ["lasa_sshape_0.csv", "lasa_sshape_1.csv", "lasa_angle_0.csv"])
def test_a_recorded_stroke_is_reproduced_within_one_percent_of_its_extent(name):
    moved, _ = _moved(_prepared(LASA / name))
    dmp = fit_demonstrations([moved], n_kernels=60)
    error = _rollout_error(dmp, moved)
    assert _rms(error) < 0.01 * moved.extent_m, (_rms(error), moved.extent_m)
    np.testing.assert_allclose(dmp.y0, START, atol=1e-12)


def test_several_demonstrations_are_fitted_together_within_their_own_spread():
    moved = [_moved(_prepared(path))[0] for path in SSHAPES]
    spread_rms, spread_worst = position_spread(moved)
    dmp = fit_demonstrations(moved, n_kernels=60)
    mean = np.mean([demonstration.position for demonstration in moved], axis=0)
    # The rollout's sample k is the state after step k + 1.
    rollout = dmp.rollout(PERIOD_S, moved[0].duration_s)
    n = min(len(rollout.y), len(mean) - 1)
    fit_error = np.linalg.norm(rollout.y[:n] - mean[1:n + 1], axis=1)
    # The three people's strokes differ by millimetres; the fit to all of them lies closer to
    # their mean than they lie to it.
    assert 0.002 < spread_rms < spread_worst
    assert _rms(fit_error) < spread_rms, (_rms(fit_error), spread_rms)
    # Against any one file the fit is as far as that file is from the others, not closer.
    single = fit_demonstrations(moved[:1], n_kernels=60)
    assert _rms(_rollout_error(single, moved[0])) < _rms(_rollout_error(dmp, moved[0]))


def test_a_taught_stroke_moved_to_a_goal_10_cm_away_keeps_its_shape():
    prepared = _prepared(SSHAPES[0])
    demo_vector = prepared.goal - prepared.start
    # 10 cm away from the demonstration's own goal, in the table plane.
    side = np.cross([0.0, 0.0, 1.0], demo_vector / np.linalg.norm(demo_vector))
    goal = START + demo_vector + 0.10 * side
    moved, mapping = _moved(prepared, goal=goal)
    dmp = fit_demonstrations([moved], n_kernels=60)
    rollout = dmp.rollout(PERIOD_S, moved.duration_s)
    # The shape: the run carried back by the inverse of the map, against the demonstration.
    back = (rollout.y - START) @ mapping.rotation / mapping.scale + prepared.start
    n = min(len(back), len(prepared.position) - 1)
    shape_error = np.linalg.norm(back[:n] - prepared.position[1:n + 1], axis=1)
    assert _rms(shape_error) < 0.002, _rms(shape_error)
    np.testing.assert_allclose(rollout.y[-1], goal, atol=0.002)
    # It stays in the plane it was drawn in, turned about the plane's normal.
    np.testing.assert_allclose(mapping.rotation @ [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(rollout.y[:, 2], START[2], atol=1e-9)


def test_the_map_stays_sane_where_a_start_goal_component_is_zero():
    # A stroke whose start and goal share y exactly (a per-axis scale would divide by 0 there),
    # moved to a goal 5 cm off that line: turned and scaled, no component blows up.
    prepared = _prepared(SSHAPES[0])
    demo_vector = prepared.goal - prepared.start
    angle = -math.atan2(demo_vector[1], demo_vector[0])
    turn = np.array([[math.cos(angle), -math.sin(angle), 0.0],
                     [math.sin(angle), math.cos(angle), 0.0], [0.0, 0.0, 1.0]])
    along_x = checked_demonstration(prepared.t, (prepared.position - prepared.start) @ turn.T,
                                    None, "along x")
    along_x = prepare_demonstration(along_x, PERIOD_S, 0.0)
    assert abs(along_x.goal[1] - along_x.start[1]) < 1e-12
    length = float(np.linalg.norm(demo_vector))
    goal = START + np.array([length, 0.05, 0.0])
    moved, mapping = _moved(along_x, goal=goal)
    assert mapping.scale == pytest.approx(math.hypot(length, 0.05) / length, rel=1e-12)
    assert np.max(np.ptp(moved.position, axis=0)) < 1.2 * mapping.scale * along_x.extent_m
    np.testing.assert_allclose(moved.position[-1], goal, atol=1e-12)


def test_a_closed_stroke_is_only_translated_and_refuses_a_goal_of_its_own():
    t = np.linspace(0.0, 2.0, 401)
    circle = 0.05 * np.stack([np.cos(np.pi * t) - 1.0, np.sin(np.pi * t), 0.0 * t], axis=1)
    prepared = prepare_demonstration(checked_demonstration(t, circle, None, "circle"), PERIOD_S)
    mapping = similarity_map(prepared.start, prepared.goal, START, START, 0.01)
    assert mapping.scale == 1.0 and np.array_equal(mapping.rotation, np.eye(3))
    with pytest.raises(ValueError, match=r"no direction to turn the demonstration by"):
        similarity_map(prepared.start, prepared.goal, START, START + [0.1, 0.0, 0.0], 0.01)


def test_unevenly_sampled_noisy_recordings_are_smoothed_not_differenced(tmp_path):
    clean = load_demonstration(SSHAPES[0])
    rng = np.random.default_rng(7)
    # Irregular sample times (30-70 % of the mean step jitter) and 0.2 mm of position noise.
    steps = np.diff(clean.t).mean() * rng.uniform(0.3, 1.7, clean.t.size - 1)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    t *= clean.duration_s / t[-1]
    position = np.stack([np.interp(t, clean.t, clean.position[:, axis]) for axis in range(3)],
                        axis=1)
    noisy = position + rng.normal(0.0, 2e-4, position.shape)
    path = write_demonstration_csv(tmp_path / "noisy.csv", t, noisy)
    reference = prepare_demonstration(clean, PERIOD_S, 0.0)
    smoothed = prepare_demonstration(load_demonstration(path), PERIOD_S, 0.1)
    differenced = prepare_demonstration(load_demonstration(path), PERIOD_S, 0.0)
    assert np.allclose(smoothed.t, reference.t)

    def velocity_error(prepared):
        return _rms(prepared.velocity[20:-20] - reference.velocity[20:-20])

    # Raw differences amplify the noise by 1/dt; the filter does not.
    assert velocity_error(smoothed) < 0.2 * velocity_error(differenced)
    moved, _ = _moved(smoothed)
    dmp = fit_demonstrations([moved], n_kernels=60)
    clean_moved, _ = _moved(reference)
    assert _rms(_rollout_error(dmp, clean_moved)) < 0.01 * clean_moved.extent_m


def test_orientations_are_fitted_on_the_positions_phase_within_half_a_degree(tmp_path):
    stroke = load_demonstration(SSHAPES[0])  # a stroke that starts at rest
    progress = stroke.t / stroke.duration_s
    # The tool, pointing down, turns 40 deg about world z and tilts by up to 15 deg and back as
    # it draws, from rest to rest (quaternion_exp takes half the rotation vector).
    down = np.array([0.0, 1.0, 0.0, 0.0])
    turn = quaternion_exp(np.outer((1.0 - np.cos(np.pi * progress)) * math.radians(10.0),
                                   [0.0, 0.0, 1.0]))
    tilt = quaternion_exp(np.outer(np.sin(np.pi * progress) ** 2 * math.radians(7.5),
                                   [1.0, 0.0, 0.0]))
    orientation = quaternion_multiply(quaternion_multiply(turn, tilt), down)
    path = write_demonstration_csv(tmp_path / "pose.csv", stroke.t, stroke.position,
                                   orientation)
    prepared = _prepared(path)
    moved, _ = _moved(prepared)
    pose = fit_demonstrations([moved], n_kernels=60)
    pose.reset()
    angles, positions = [], []
    for index in range(1, len(moved.t)):
        y, q = pose.step(moved.t[index] - moved.t[index - 1])
        angles.append(math.degrees(np.linalg.norm(rotation_vector_between(
            q, moved.orientation[index]))))
        positions.append(np.linalg.norm(y - moved.position[index]))
    assert max(angles) < 0.5, max(angles)
    assert _rms(np.array(positions)) < 0.01 * moved.extent_m


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.mark.parametrize("content, problem", [
    (None, "no such file"),
    ("", "empty: no header"),
    ("t,x,y,z\n", "empty: a header and no samples"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", "unreadable"),
    ("t,x,y,z\n0,0,0,0\n0.1,0,0,0\n0.05,0,0,0\n0.2,0,0,0\n", "times that do not increase"),
    ("t,x,y,z\n0,0,0,0\n0.1,nan,0,0\n0.2,0,0,0\n0.3,0,0,0\n", "not finite"),
    ("t,x,y,z\n0,0,0,0\n0.1,0,0,0\n", "only 2 samples"),
    ("t,x,y\n0,0,0\n0.1,0,0\n0.2,0,0\n0.3,0,0\n", "no column z"),
    ("t,x,y,z,qw,qx\n0,0,0,0,1,0\n", "give all of qw, qx, qy, qz or none"),
    ("t,x,y,z,qw,qx,qy,qz\n" + "".join(f"{0.1 * k},0,0,0,1,0.2,0,0\n" for k in range(4)),
     "a quaternion of norm 1.0198"),
    ("t,x,y,z\n0,0,0,0\n0.1,0,zero,0\n", "not a number"),
])
def test_a_bad_file_is_refused_with_its_name_and_the_problem(tmp_path, content, problem):
    path = tmp_path / "demo.csv"
    if isinstance(content, bytes):
        path.write_bytes(content)
    elif content is not None:
        _write(path, content)
    with pytest.raises(DemonstrationError) as raised:
        load_demonstration(path)
    message = str(raised.value)
    assert str(path) in message and problem in message, message
    assert "\n" not in message


def test_npz_files_and_csv_round_trips(tmp_path):
    recorded = load_demonstration(SSHAPES[2])
    np.savez(tmp_path / "demo.npz", t=recorded.t + 3.0, position=recorded.position)
    from_npz = load_demonstration(tmp_path / "demo.npz")
    np.testing.assert_allclose(from_npz.t, recorded.t, rtol=0.0, atol=1e-12)
    assert np.array_equal(from_npz.position, recorded.position)
    np.savez(tmp_path / "wrong.npz", times=recorded.t)
    with pytest.raises(DemonstrationError, match=r"wrong\.npz: arrays \['times'\]"):
        load_demonstration(tmp_path / "wrong.npz")
    path = write_demonstration_csv(tmp_path / "again.csv", recorded.t, recorded.position,
                                   comment="a comment")
    again = load_demonstration(path)
    np.testing.assert_allclose(again.position, recorded.position, rtol=0.0, atol=1e-9)


def test_a_recording_too_short_for_the_smoothing_window_is_refused():
    t = np.linspace(0.0, 0.02, 5)
    short = checked_demonstration(t, np.zeros((5, 3)), None, "short.csv")
    with pytest.raises(DemonstrationError, match=r"short\.csv: too short for the smoothing"):
        prepare_demonstration(short, PERIOD_S, 0.1)
    with pytest.raises(DemonstrationError, match=r"short\.csv: too short: 0\.02 s gives 5"):
        prepare_demonstration(short, PERIOD_S, 0.0, min_samples=60)
