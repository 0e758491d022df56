"""The node's start-up heap freeze (lego_planner_ros/runner.py): garbage is collected first, what
is alive goes to the GC's permanent generation, so later full passes do not walk it."""
import gc
import weakref

from lego_planner_ros.runner import freeze_startup_heap


class _Node:
    pass


def test_freeze_collects_garbage_first_and_freezes_what_is_alive():
    gc.unfreeze()
    cycle = _Node()
    cycle.me = cycle  # garbage only a collection frees
    dead = weakref.ref(cycle)
    del cycle
    alive = _Node()
    try:
        freeze_startup_heap()
        assert dead() is None, "the cyclic garbage was frozen instead of freed"
        assert gc.get_freeze_count() > 0
        # frozen: a full pass no longer sees the objects alive at the freeze
        assert not any(o is alive for o in gc.get_objects())
    finally:
        gc.unfreeze()
    assert any(o is alive for o in gc.get_objects())
