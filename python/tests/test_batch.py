"""Batch stepping: the same results as stepping each world alone, in parallel with
the GIL released."""

import threading
import time

import numpy as np
import pytest

import viscera

from conftest import box_tets


def beams(k):
    pts, tets = box_tets((0.0, -0.01, -0.01), (0.1, 0.02, 0.02), (10, 2, 2))
    worlds = []
    for i in range(k):
        b = viscera.SceneBuilder()
        body = b.add_solid(pts, tets)
        b.pin(body, np.flatnonzero(pts[:, 0] < 1e-6))
        # A different tip load per world.
        b.add_load(body, int(np.argmax(pts[:, 0])), (0.0, 0.0, -0.01 * i))
        worlds.append(b.build())
    return worlds


def test_batch_equals_stepping_each_alone():
    alone = beams(5)
    together = [w.copy() for w in alone]
    for w in alone:
        w.step_n(12)
    batch = viscera.Batch(together, threads=2)
    assert len(batch) == 5
    batch.step(12)
    for a, b, p in zip(alone, together, batch.positions()):
        assert b.frame == 12
        np.testing.assert_array_equal(a.positions(), b.positions())
        np.testing.assert_array_equal(a.positions(), p)
    # The loads differ, so do the worlds.
    assert not np.array_equal(alone[0].positions(), alone[4].positions())
    assert batch[1] is together[1] and batch[-1] is together[4]


def test_batch_advances_scripts_as_alone():
    alone = [viscera.World.default_scene(), viscera.World.embedded("beam", 200)]
    batch = viscera.Batch([w.copy() for w in alone])
    for w in alone:
        w.advance(8)
    batch.advance(8)
    for a, b in zip(alone, batch.worlds):
        np.testing.assert_array_equal(a.positions(), b.positions())
        np.testing.assert_array_equal(a.tool_wrench(0)[0] if a.tool_count else 0, b.tool_wrench(0)[0] if b.tool_count else 0)


def test_batch_refuses_duplicates_and_scriptless_advance():
    w = beams(1)[0]
    with pytest.raises(viscera.VisceraError, match="worlds 0 and 1 are the same world"):
        viscera.Batch([w, w])
    with pytest.raises(viscera.WrongStateError, match="world 0 of the batch was made by the builder"):
        viscera.Batch([w]).advance()
    with pytest.raises(viscera.VisceraError, match="threads = 0"):
        viscera.Batch([w], threads=0)


def test_the_gil_is_released_while_a_batch_steps():
    worlds = [viscera.World.default_scene() for _ in range(2)]
    batch = viscera.Batch(worlds, threads=1)
    stamps = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=tick)
    t.start()
    time.sleep(0.05)
    t0 = time.perf_counter()
    batch.step(40)
    t1 = time.perf_counter()
    stop.set()
    t.join()
    assert t1 - t0 > 0.2, "the step is long enough to tell"
    # Ticks in the middle of the step: with the GIL held there would be none.
    lo, hi = t0 + 0.25 * (t1 - t0), t1 - 0.25 * (t1 - t0)
    inside = [s for s in stamps if lo < s < hi]
    assert len(inside) > 10, (len(inside), t1 - t0)


def test_a_world_single_step_releases_the_gil_too():
    w = viscera.World.default_scene()
    stamps = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=tick)
    t.start()
    time.sleep(0.05)
    t0 = time.perf_counter()
    w.step_n(40)
    t1 = time.perf_counter()
    stop.set()
    t.join()
    lo, hi = t0 + 0.25 * (t1 - t0), t1 - 0.25 * (t1 - t0)
    assert len([s for s in stamps if lo < s < hi]) > 10
