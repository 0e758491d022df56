"""lego_planner_ros.world.WorldState: a query waits for the maps received before it, never longer."""
from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import pytest

from lego_planner_ros.world import WorldState

pytestmark = pytest.mark.ros  # imports the node's message types


def world(seq):
    return SimpleNamespace(map=SimpleNamespace(seq=seq))


def later(delay, fn, *args):
    t = threading.Timer(delay, fn, args)
    t.start()
    return t


def test_no_map_no_wait():
    st = WorldState()
    t0 = time.monotonic()
    assert st.current(5.0) == (None, 0)
    assert time.monotonic() - t0 < 0.5


def test_waits_for_a_received_map_then_plans_on_it():
    st = WorldState()
    st.install(world(st.receive()))
    seq = st.receive()  # map 2 received, being ingested
    timer = later(0.3, st.install, world(seq))
    t0 = time.monotonic()
    w, pending = st.current(5.0)
    assert w.map.seq == 2 and pending == 0 and 0.2 < time.monotonic() - t0 < 3.0
    timer.join()


def test_times_out_with_the_pending_map_named():
    st = WorldState()
    st.install(world(st.receive()))
    seq = st.receive()
    t0 = time.monotonic()
    w, pending = st.current(0.2)
    assert pending == seq == 2 and w.map.seq == 1  # the caller must not use w: it is older
    assert 0.15 < time.monotonic() - t0 < 2.0


def test_rejected_or_superseded_maps_end_the_wait():
    st = WorldState()
    st.install(world(st.receive()))
    bad = st.receive()
    later(0.1, st.done, bad).join()
    assert st.current(1.0) == (st.world, 0) and st.world.map.seq == 1
    # maps 3 and 4 received; 3 is superseded (never built), 4 installed: a query that came after 3 gets 4
    three, four = st.receive(), st.receive()
    later(0.1, st.install, world(four))
    w, pending = st.current(5.0)
    assert w.map.seq == four and pending == 0
    st.done(three)  # the late 'done' of a superseded map changes nothing
    assert st.world.map.seq == four


def test_an_older_world_never_replaces_a_newer_one():
    st = WorldState()
    a, b = st.receive(), st.receive()
    st.install(world(b))
    st.install(world(a))
    assert st.world.map.seq == b


def test_cold_start_waits_for_the_first_map_when_a_publisher_is_known():
    st = WorldState()
    def arrive():
        st.install(world(st.receive()))
    later(0.3, arrive)
    w, pending = st.current(5.0, first_map_expected=True)
    assert w.map.seq == 1 and pending == 0
    st2 = WorldState()
    t0 = time.monotonic()
    assert st2.current(0.2, first_map_expected=True) == (None, 0)
    assert time.monotonic() - t0 >= 0.15


def _snap(data, seq, resolution=0.05, frame="map"):
    from builtin_interfaces.msg import Time

    from lego_planner_ros.convert import MapSnapshot

    return MapSnapshot(data, resolution, (0.0, 0.0, 0.0), frame, Time(sec=100 + seq), seq)


def test_world_cache_reuses_a_world_of_the_same_cells_and_settings():
    import numpy as np

    from lego_planner_ros.params import Settings
    from lego_planner_ros.world import WorldCache, build_world

    a = np.zeros((60, 80), dtype=np.int8)
    a[20:40, 30:35] = 100
    b = a.copy()
    b[0, 0] = 100
    s = Settings(sampler="halton")
    cache = WorldCache(max_worlds=2)
    first, _ = build_world(_snap(a, 1), s)
    cache.add(first)
    again = cache.reuse(_snap(a.copy(), 3), s)  # the same cells in a new message
    assert again is not None and again.map.seq == 3 and again.map.stamp.sec == 103
    assert again.domain is first.domain and again.planner is first.planner
    assert first.map.seq == 1  # the cached world itself is unchanged
    assert cache.reuse(_snap(b, 4), s) is None  # one cell differs
    assert cache.reuse(_snap(a, 5, resolution=0.1), s) is None
    assert cache.reuse(_snap(a, 6, frame="odom"), s) is None
    assert cache.reuse(_snap(a, 7), Settings(sampler="halton", robot_radius=0.3)) is None  # other settings
    # the oldest world goes beyond max_worlds
    for k, data in enumerate((b, np.ones_like(a) * 0)):
        data = data.copy()
        data[1, 1 + k] = 100
        cache.add(build_world(_snap(data, 10 + k), s)[0])
    assert len(cache) == 2 and cache.reuse(_snap(a, 12), s) is None
    cache.clear()
    assert len(cache) == 0
