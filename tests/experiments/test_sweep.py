"""``coupled-dmp sweep``: the axes, the same numbers one by one, on a process pool and on a Dask
LocalCluster, resuming, and bad input refused before anything runs."""

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from coupled_dmp.experiments import sweep
from coupled_dmp.experiments.cli import main
from coupled_dmp.station.runs import results

SCENARIO = "contact-short"
#: A 2 s motion into the box: each point's epoch takes about a second (in 1.5 s the arm meets the
#: box so fast that the force passes task.safety.max_force_n and the epoch stops as blown up).
BASE = "{task: {settle_time_s: 0.2, arms: {left: {motion: {duration_s: 2.0}}}}}"
#: Gains the arm-aware check accepts with tau = 2 s (up to about 0.0062 m/N).
AXES = [sweep.SweepAxis("task.arms.left.coupling.c", ("0.002", "0.004"))]
EPOCHS = 2


def test_an_axis_is_a_dotted_key_and_yaml_values():
    axis = sweep.parse_axis("obstacles.ball.pose.xyz_m=[0.7, 0.45, 1.0],[0.7, 0.48, 1.0]")
    assert axis == sweep.SweepAxis("obstacles.ball.pose.xyz_m",
                                   ("[0.7, 0.45, 1.0]", "[0.7, 0.48, 1.0]"))
    points = sweep.sweep_points([sweep.parse_axis("a.b=1,2"), sweep.parse_axis("a.c=x,'y, z'")])
    assert points == [{"a.b": "1", "a.c": "x"}, {"a.b": "1", "a.c": "'y, z'"},
                      {"a.b": "2", "a.c": "x"}, {"a.b": "2", "a.c": "'y, z'"}]
    assert sweep.overrides_text(points[1]) == "{a: {b: 1, c: 'y, z'}}"


@pytest.mark.parametrize("text, message", [
    ("task.arms.left.coupling.c", r"--set must be KEY=V1,V2,\.\.\. .*got 'task"),
    ("=1,2", r"--set must be KEY=V1,V2"),
    ("a..b=1", r"--set must be KEY=V1,V2"),
    ("a.b=1,,2", r"--set a\.b: every value must be non-empty"),
    ("a.b=1,1", r"--set a\.b: a value is given twice"),
    ("a.b=[1, 2", r"--set a\.b: the value '\[1, 2' is not YAML"),
])
def test_a_bad_axis_is_refused_naming_it(text, message):
    with pytest.raises(ValueError, match=message):
        sweep.parse_axis(text)


def test_a_bad_key_or_value_is_refused_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "sweep"
    code = main(["sweep", SCENARIO, "--set", "task.arms.left.coupling.c=0.01,-1", "--epochs",
                 "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert "point_002" in err and "task.arms.left.coupling.c must be > 0, " \
        "got -1" in err, err
    assert not out.exists()
    assert main(["sweep", SCENARIO, "--set", "task.arms.left.coupling.cc=0.01", "--epochs", "1",
                 "--out", str(out)]) == 2
    assert "task.arms.left.coupling.cc: unknown key" in capsys.readouterr().err
    assert not out.exists()
    assert main(["sweep", SCENARIO, "--set", "a.b=1", "--set", "a.b=2", "--epochs", "1",
                 "--out", str(out)]) == 2
    assert "--set names a key twice" in capsys.readouterr().err


def _comparable(row: dict) -> dict:
    return {key: value for key, value in row.items() if key != "wall_time_s"}


def _memory(folder: Path) -> dict[str, np.ndarray]:
    with np.load(folder / results.MEMORY_FILE) as stored:
        return {key: stored[key] for key in stored.files}


@pytest.fixture(scope="module")
def one_by_one(tmp_path_factory):
    """The points run one after another in this process: the reference numbers."""
    out = tmp_path_factory.mktemp("one_by_one")
    rows = [sweep.run_point(sweep.PointTask(index, SCENARIO, None, BASE, point, EPOCHS,
                                            str(out / sweep.point_folder(index))))
            for index, point in enumerate(sweep.sweep_points(AXES), start=1)]
    return out, rows


@pytest.fixture(scope="module")
def pooled(tmp_path_factory):
    out = tmp_path_factory.mktemp("pooled") / "sweep"
    rows = sweep.run_sweep(SCENARIO, AXES, EPOCHS, out, workers=2, base_text=BASE)
    return out, rows


def _assert_same_points(rows, folder, reference_rows, reference_folder):
    assert [_comparable(row) for row in rows] == [_comparable(row) for row in reference_rows]
    for row in reference_rows:
        mine, theirs = _memory(folder / row["folder"]), _memory(reference_folder / row["folder"])
        assert sorted(mine) == sorted(theirs)
        for key in theirs:
            np.testing.assert_array_equal(mine[key], theirs[key], err_msg=key)


def test_the_process_pool_gives_the_numbers_of_the_points_run_one_by_one(one_by_one, pooled):
    reference_folder, reference = one_by_one
    out, rows = pooled
    _assert_same_points(rows, out, reference, reference_folder)
    # The points differ and learn: the gain matters, and the second epoch presses less.
    assert rows[0]["first"]["peak_force_N"] != rows[1]["first"]["peak_force_N"]
    for row in rows:
        assert row["status"] == "complete" and row["epochs_completed"] == EPOCHS
        assert row["last"]["peak_force_N"] < 0.8 * row["first"]["peak_force_N"], row


def test_the_tables_hold_a_row_per_point(pooled, assert_real_png):
    out, rows = pooled
    saved = json.loads((out / sweep.SWEEP_JSON).read_text())
    assert saved["scenario"] == SCENARIO and saved["epochs"] == EPOCHS
    assert saved["rows"] == rows
    with open(out / sweep.SWEEP_CSV, newline="") as stream:
        table = list(csv.DictReader(stream))
    assert [line["task.arms.left.coupling.c"] for line in table] == ["0.002", "0.004"]
    for line, row in zip(table, rows):
        assert float(line["first.peak_force_N"]) == row["first"]["peak_force_N"]
        assert float(line["last.rms_force_error_N"]) == row["last"]["rms_force_error_N"]
        assert line["status"] == "complete"
    assert_real_png(out / sweep.SWEEP_PLOT)
    assert sorted(path.name for path in out.iterdir()) == [
        "point_001", "point_002", "sweep.csv", "sweep.json", "sweep.png"]


def test_a_dask_local_cluster_gives_the_same_numbers(one_by_one, tmp_path):
    distributed = pytest.importorskip("distributed", reason="pip install 'coupled-dmp[cluster]'")
    reference_folder, reference = one_by_one
    out = tmp_path / "dask"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        code = main(["sweep", SCENARIO, "--set", "task.arms.left.coupling.c=0.002,0.004",
                     "--epochs", str(EPOCHS), "--out", str(out), "--scenario-text", BASE,
                     "--scheduler", cluster.scheduler_address, "--quiet"])
    assert code == 0
    rows = json.loads((out / sweep.SWEEP_JSON).read_text())["rows"]
    _assert_same_points(rows, out, reference, reference_folder)


def test_a_resumed_sweep_skips_complete_points_and_finishes_the_others(pooled, tmp_path,
                                                                        monkeypatch):
    source, rows = pooled
    out = tmp_path / "interrupted"
    shutil.copytree(source, out)
    # As if the sweep had stopped during point 2's second epoch.
    saved = json.loads((out / sweep.SWEEP_JSON).read_text())
    saved["rows"] = saved["rows"][:1]
    (out / sweep.SWEEP_JSON).write_text(json.dumps(saved))
    point = out / "point_002"
    summary = results.read_summary(point)
    summary["epochs"] = summary["epochs"][:1]
    (point / results.SUMMARY_FILE).write_text(json.dumps(summary))
    (point / "epoch_002.npz").unlink()

    ran = []
    execute = sweep.run_points

    def recording(tasks, workers, scheduler):
        ran.extend(task.index for task in tasks)
        return execute(tasks, workers, scheduler)

    monkeypatch.setattr(sweep, "run_points", recording)
    with pytest.raises(ValueError, match=r"already holds a sweep .*pass --resume"):
        sweep.run_sweep(SCENARIO, AXES, EPOCHS, out, base_text=BASE)
    with pytest.raises(ValueError, match=r"cannot resume the sweep .*epochs differ"):
        sweep.run_sweep(SCENARIO, AXES, EPOCHS + 1, out, base_text=BASE, resume=True)
    resumed = sweep.run_sweep(SCENARIO, AXES, EPOCHS, out, base_text=BASE, resume=True,
                              workers=1)
    assert ran == [2]
    _assert_same_points(resumed, out, rows, source)
