"""``ilc_memory.npz`` (station/runs/results.py ``memory_arrays``, ``load_memories``): every
memory saved with its kind, a periodic memory rebuilt exactly and rolled back to the end of an
epoch however many per-period updates the epoch made, old files without kinds, damaged files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coupled_dmp.controllers.ilc import ILCMemory
from coupled_dmp.controllers.periodic_ilc import PeriodicILCMemory
from coupled_dmp.station.runs import results

SAMPLES = 80


def _period(memory: PeriodicILCMemory, index: int) -> None:
    """Record one period of a made-up error (N) that differs from period to period and learn
    from it (as ``ILCMemorySystem(per_period=True)`` does at the phase's wrap)."""
    phases = 2 * math.pi * np.arange(SAMPLES) / SAMPLES
    for k, phi in enumerate(phases):
        memory.record(float(phi), [math.sin(phi + index), 0.5 * index, math.cos(2 * phi)],
                      t=(index * SAMPLES + k) * 0.01)
    memory.update()


def _periodic(epochs: int, periods_per_epoch: int = 3) -> PeriodicILCMemory:
    """A memory learned per period, ``periods_per_epoch`` updates per epoch, with a Q filter."""
    memory = PeriodicILCMemory(3, n_kernels=12, q=0.97, l=0.9, c=0.02, q_filter_hz=4.0,
                               lead_samples=2)
    for epoch in range(epochs):
        for period in range(periods_per_epoch):
            _period(memory, epoch * periods_per_epoch + period)
        # A partly recorded last period, dropped at the epoch's end.
        memory.record(0.1, [1.0, 2.0, 3.0], t=1e3 + epoch)
        memory.end_epoch()
    return memory


def _discrete(epochs: int) -> ILCMemory:
    memory = ILCMemory(3, n_kernels=10)
    x = np.exp(-np.linspace(0.0, 4.0, 60))
    for epoch in range(epochs):
        memory.update(x, np.outer(np.sin(3 * x) + epoch, [1.0, -0.5, 0.2]))
    return memory


def _save(tmp_path, memories, epochs_completed):
    path = tmp_path / results.MEMORY_FILE
    results.save_npz(path, results.memory_arrays(memories, epochs_completed))
    return path


def test_a_periodic_memory_round_trips_exactly_and_rolls_back_to_the_end_of_an_epoch(tmp_path):
    memory = _periodic(3)
    assert memory.n_updates == 9 and memory.epoch_ends_ == [3, 6, 9]
    reference = _periodic(2)  # the same memory, stopped after epoch 2
    path = _save(tmp_path, {"left": memory}, 3)

    (loaded,) = results.load_memories(path, 3).values()
    assert isinstance(loaded, PeriodicILCMemory)
    assert (loaded.q, loaded.l, loaded.c, loaded.q_filter_hz, loaded.lead_samples,
            loaded.basis.width) == (0.97, 0.9, 0.02, 4.0, 2, memory.basis.width)
    np.testing.assert_array_equal(loaded.weights_, memory.weights_)
    np.testing.assert_array_equal(np.stack(loaded.history_), np.stack(memory.history_))
    assert loaded.epoch_ends_ == [3, 6, 9]

    # Saved after epoch 3, the summary listing 2 (a run killed between the two files): the
    # memory is as it was at the end of epoch 2, after its 6th update, not its 2nd.
    rolled_back = results.load_memories(path, 2)["left"]
    assert rolled_back.n_updates == 6 and rolled_back.epoch_ends_ == [3, 6]
    np.testing.assert_array_equal(rolled_back.weights_, reference.weights_)
    np.testing.assert_array_equal(np.stack(rolled_back.history_), np.stack(reference.history_))
    # And it learns on from there as the memory stopped after epoch 2 does.
    for period in range(3):
        _period(rolled_back, 6 + period)
    rolled_back.end_epoch()
    np.testing.assert_array_equal(rolled_back.weights_, memory.weights_)
    assert results.load_memories(path, 0)["left"].n_updates == 0

    # Taken over by the run's own memory (load_state), and refused beyond the saved epochs.
    fresh = PeriodicILCMemory(3, n_kernels=12)
    fresh.load_state(memory, 1)
    np.testing.assert_array_equal(fresh.weights_, memory.history_[3])
    with pytest.raises(ValueError, match=r"n_epochs must be an integer in \[0, 3\].*got 4"):
        fresh.load_state(memory, 4)
    with pytest.raises(results.CorruptResultError,
                       match=r"holds 3 epochs of the left memory \(PeriodicILCMemory\).*lists 4"):
        results.load_memories(path, 4)


def test_a_memory_learned_once_per_epoch_rolls_back_to_that_epoch(tmp_path):
    memory = PeriodicILCMemory(3, n_kernels=12)
    phases = 2 * math.pi * np.arange(SAMPLES) / SAMPLES
    for epoch in range(3):
        memory.update(phases, np.outer(np.cos(phases) + epoch, [0.0, 0.0, 1.0]))
        memory.end_epoch()
    loaded = results.load_memories(_save(tmp_path, {"left": memory}, 3), 1)["left"]
    assert loaded.epoch_ends_ == [1]
    np.testing.assert_array_equal(loaded.weights_, memory.history_[1])


def test_a_mixed_file_loads_each_memory_as_its_kind(tmp_path):
    periodic, discrete = _periodic(2), _discrete(2)
    path = _save(tmp_path, {"left": periodic, "left_torque": discrete, "right": _discrete(2)}, 2)
    with np.load(path) as stored:
        assert str(stored["left.kind"]) == "PeriodicILCMemory"
        assert str(stored["left_torque.kind"]) == "ILCMemory"
    loaded = results.load_memories(path, 1)
    assert list(loaded) == ["left", "left_torque", "right"]
    assert isinstance(loaded["left"], PeriodicILCMemory)
    assert type(loaded["left_torque"]) is ILCMemory and type(loaded["right"]) is ILCMemory
    np.testing.assert_array_equal(loaded["left"].weights_, periodic.history_[3])
    np.testing.assert_array_equal(loaded["left_torque"].weights_, discrete.history_[1])


def test_a_file_saved_before_kinds_loads_as_ilc_memories(tmp_path):
    memory = _discrete(2)
    arrays = results.memory_arrays({"left": memory, "right": _discrete(1)}, 1)
    for key in [key for key in arrays if key.endswith(".kind")]:
        del arrays[key]
    path = tmp_path / results.MEMORY_FILE
    results.save_npz(path, arrays)
    loaded = results.load_memories(path, 1)
    assert type(loaded["left"]) is ILCMemory and type(loaded["right"]) is ILCMemory
    np.testing.assert_array_equal(loaded["left"].weights_, memory.history_[1])


@pytest.mark.parametrize("damage, message", [
    (lambda arrays: arrays.update({"left.kind": np.array("SpringMemory")}),
     r"the left memory's kind 'SpringMemory' is not one of \['ILCMemory', 'PeriodicILCMemory'\]"),
    (lambda arrays: arrays.pop("left.kernel_width"),
     r"the left memory \(PeriodicILCMemory\) cannot be rebuilt \(arrays is missing "
     r"\['kernel_width'\]"),
    (lambda arrays: arrays.update({"left.epoch_ends": np.array([3, 7])}),
     r"the left memory \(PeriodicILCMemory\) cannot be rebuilt \(epoch_ends must be "
     r"non-decreasing update counts in \[0, 6\].*\[3, 7\]"),
    (lambda arrays: arrays.update({"left.kind": np.array("ILCMemory")}),
     r"the left memory \(ILCMemory\) cannot be rebuilt \(arrays is missing \['alpha_x'"),
    (lambda arrays: arrays.pop("left.kind") is not None and arrays.pop("left.epoch_ends"),
     r"the left memory is a PeriodicILCMemory saved without its kind and epoch ends"),
])
def test_a_memory_that_cannot_be_rebuilt_is_refused_naming_the_file_and_memory(
        tmp_path, damage, message):
    arrays = results.memory_arrays({"left": _periodic(2), "left_torque": _discrete(2)}, 2)
    damage(arrays)
    path = tmp_path / results.MEMORY_FILE
    results.save_npz(path, arrays)
    with pytest.raises(results.CorruptResultError, match=f"^{path}: {message}"):
        results.load_memories(path, 2)


def test_a_periodic_memory_saved_before_epoch_ends_has_no_ended_epoch():
    arrays = _periodic(1).to_arrays()
    del arrays["epoch_ends"]
    memory = PeriodicILCMemory.from_arrays(arrays)
    assert memory.n_updates == 3 and memory.n_epochs == 0
