"""Where dataset tasks run: the registry of data engines (``lego-dataset --engine NAME``).

An engine runs ``fn(common, task.spec, list(task.problems))`` for every task and hands each result
to ``on_done(task, result)`` in the calling process as soon as it is back (in any order: the caller
orders results by task id). Engines share one contract:

- a task that raises stops the run: the tasks still queued or running are cancelled and
  ``TaskFailed`` names the task (world, seed, problems) and the cause;
- a task whose worker process dies is run again, at most ``max_retries`` times (Ray's own
  ``max_retries``; the local pool, where a dead worker breaks the pool and every outstanding task
  with it, reruns those and gives a task that saw more breaks one last run alone, to name the one
  that kills its worker);
- Ctrl-C (KeyboardInterrupt) cancels and stops every job the engine started, then propagates.

``local`` is a process pool on this machine (in-process when ``workers`` is 1); ``ray`` submits one
Ray task per work unit to a cluster (``address``: "auto", "HOST:PORT", a ``ray://`` URL) or, with no
address, to a local Ray started for the run with ``workers`` CPUs and shut down after it. A Ray
already initialized in this process (``ray.init`` by the caller) is used as it is.
"""
from __future__ import annotations

import contextlib
import signal
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Callable, Sequence

from lego_core.data.problems import WorldSpec


@dataclass(frozen=True)
class Task:
    """One work unit: problems ``problems`` of world ``spec``; ``id`` orders results and names shards."""

    id: int
    spec: WorldSpec
    problems: tuple[int, ...]

    def describe(self) -> str:
        where = f"seed {self.spec.seed}" if self.spec.kind == "2d" else f"map {self.spec.map_path}"
        span = f"{self.problems[0]}..{self.problems[-1]}" if len(self.problems) > 1 else f"{self.problems[0]}"
        return f"task {self.id} (world {self.spec.index}, {where}, problems {span})"


class TaskFailed(RuntimeError):
    """A task raised (or its worker died more than ``max_retries`` times); the run stopped."""

    def __init__(self, task: Task, cause: str):
        super().__init__(f"{task.describe()} failed: {cause}")
        self.task = task
        self.cause = cause


OnDone = Callable[[Task, dict], None]


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops the workers


class LocalEngine:
    """A process pool on this machine; ``workers`` 1 runs the tasks in this process."""

    name = "local"
    startup_s = 0.0

    def __init__(self, address: str | None = None):
        if address is not None:
            raise ValueError("the local engine takes no address (--ray-address is for --engine ray)")

    def run(self, fn: Callable, common, tasks: Sequence[Task], on_done: OnDone, workers: int = 1,
            max_retries: int = 2) -> None:
        if workers <= 1:
            for task in tasks:
                try:
                    result = fn(common, task.spec, list(task.problems))
                except (KeyboardInterrupt, SystemExit):
                    raise
                except Exception as exc:
                    raise TaskFailed(task, f"{type(exc).__name__}: {exc}") from exc
                on_done(task, result)
            return
        deaths = {task.id: 0 for task in tasks}
        remaining = list(tasks)
        while remaining:
            # A dead worker breaks the whole pool: finished results are kept, and the tasks still
            # outstanding (the culprit among them, unknown which) go to a new pool. A task that was
            # outstanding at more than max_retries breaks runs once alone: dying then, it is the one.
            remaining = self._run_pool(fn, common, remaining, on_done, workers)
            for task in list(remaining):
                deaths[task.id] += 1
                if deaths[task.id] > max_retries:
                    if self._run_pool(fn, common, [task], on_done, 1):
                        raise TaskFailed(task, f"its worker process died (running alone, after "
                                               f"{deaths[task.id]} pool breaks; max_retries={max_retries})")
                    remaining.remove(task)

    @staticmethod
    def _run_pool(fn, common, tasks: Sequence[Task], on_done: OnDone, workers: int) -> list[Task]:
        """Run ``tasks`` on a new pool; the tasks left undone if a worker died (else [])."""
        ex = ProcessPoolExecutor(max_workers=min(workers, len(tasks)), initializer=_ignore_sigint)
        pending = {}
        try:
            with _sigint_as_flag():
                pending = {ex.submit(fn, common, t.spec, list(t.problems)): t for t in tasks}
            while pending:
                with _sigint_as_flag():  # a Ctrl-C is raised here, after wait() let go of its locks
                    done, _ = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
                for fut in sorted(done, key=lambda f: pending[f].id):
                    try:
                        result = fut.result()
                    except BrokenProcessPool:
                        continue
                    except Exception as exc:
                        raise TaskFailed(pending[fut], f"{type(exc).__name__}: {exc}") from exc
                    on_done(pending.pop(fut), result)
                if any(isinstance(f.exception(), BrokenProcessPool) for f in done if f in pending):
                    left = sorted(pending.values(), key=lambda t: t.id)
                    _stop_pool(ex)
                    return left
        except BaseException:
            _stop_pool(ex)
            raise
        ex.shutdown(wait=True)
        return []


@contextlib.contextmanager
def _sigint_as_flag():
    """Inside: Ctrl-C sets the yielded Event instead of raising KeyboardInterrupt, which, raised in the
    middle of concurrent.futures (``wait`` holds every future's lock while it registers), can leave a
    lock held and hang the pool's shutdown (seen: a Ctrl-C'd run that never exited). A Ctrl-C inside
    is raised after the block. Only in the main thread (elsewhere signals cannot be caught)."""
    flag = threading.Event()
    if threading.current_thread() is not threading.main_thread():
        yield flag
        return
    previous = signal.signal(signal.SIGINT, lambda *_: flag.set())
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)
    if flag.is_set():
        raise KeyboardInterrupt


def _stop_pool(ex: ProcessPoolExecutor) -> None:
    procs = list((getattr(ex, "_processes", None) or {}).values())
    ex.shutdown(wait=False, cancel_futures=True)
    for p in procs:  # our own workers, by their handles
        p.terminate()
    for p in procs:
        p.join(timeout=5)


class RayEngine:
    """Ray tasks, one per work unit, on a cluster (``address``) or on a local Ray started for the run."""

    name = "ray"

    def __init__(self, address: str | None = None):
        self.address = address
        self.startup_s = 0.0  # the last run's ray.init (0 when Ray was already up)

    def run(self, fn: Callable, common, tasks: Sequence[Task], on_done: OnDone, workers: int = 1,
            max_retries: int = 2) -> None:
        try:
            import ray
        except ImportError:
            raise ValueError("--engine ray needs Ray: pip install 'lego-planner[ray]' (ray 2.60)") from None
        started = not ray.is_initialized()
        t0 = time.perf_counter()
        if started:
            if self.address is None:
                ray.init(num_cpus=workers, include_dashboard=False, address="local", log_to_driver=False,
                         configure_logging=False)
            else:
                ray.init(address=self.address, log_to_driver=False, configure_logging=False)
        self.startup_s = time.perf_counter() - t0 if started else 0.0
        try:
            self._run(ray, fn, common, tasks, on_done, max_retries)
        finally:
            if started:
                ray.shutdown()

    @staticmethod
    def _run(ray, fn, common, tasks, on_done, max_retries) -> None:
        from ray.exceptions import RayTaskError, TaskCancelledError

        remote = ray.remote(num_cpus=1, max_retries=max_retries, retry_exceptions=False)(fn)
        common_ref = ray.put(common)
        pending = {remote.remote(common_ref, t.spec, list(t.problems)): t for t in tasks}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    task = pending.pop(ref)
                    try:
                        result = ray.get(ref)
                    except RayTaskError as exc:
                        cause = exc.cause if getattr(exc, "cause", None) is not None else exc
                        raise TaskFailed(task, f"{type(cause).__name__}: {cause}") from None
                    except TaskCancelledError:
                        raise
                    except Exception as exc:  # a worker or node that died more than max_retries times
                        raise TaskFailed(task, f"{type(exc).__name__} after {max_retries} retries: "
                                               f"{str(exc).splitlines()[0] if str(exc) else ''}") from None
                    on_done(task, result)
        except BaseException:
            # stop our queued and running tasks (force: kill their workers), but not those already
            # finished: ray.cancel racing a task's completion can abort the driver with "Check failed:
            # it != submissible_tasks_.end() Tried to complete task that was not pending" (a Ray bug,
            # ray-project/ray#54846; seen here once when both tasks of a world failed at once). The
            # race window is the time between this wait and the cancel, not the whole run.
            finished, _ = ray.wait(list(pending), num_returns=len(pending), timeout=0) if pending else ([], [])
            for ref in set(pending) - set(finished):
                ray.cancel(ref, force=True)
            raise


#: Engine name -> class; an entry is built with ``address`` (None but for cluster engines).
ENGINES: dict[str, type] = {"local": LocalEngine, "ray": RayEngine}


def make_engine(name: str, address: str | None = None):
    """The engine registered as ``name``; ValueError naming the known ones otherwise."""
    try:
        cls = ENGINES[name]
    except KeyError:
        raise ValueError(f"unknown engine {name!r}; choose from {sorted(ENGINES)}") from None
    return cls(address=address)


__all__ = ["ENGINES", "make_engine", "Task", "TaskFailed", "LocalEngine", "RayEngine"]
