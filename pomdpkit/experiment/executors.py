"""Where episodes run: in this process, on a local process pool, or on a Dask cluster, behind one interface.

:func:`make_executor` returns a ``concurrent.futures.Executor`` (use it as a context manager);
:func:`map_unordered` runs a function over many tasks on it and yields results as they finish;
:func:`process_resource` keeps one expensive object (a simulator) per worker process for reuse across episodes.

Worker processes start with ``forkserver`` (``spawn`` where unavailable), never a plain fork: forking a process
that already holds threads or a simulator would copy them in an undefined state. Functions and arguments sent to
workers must therefore be picklable (module-level functions, plain data).
"""

from __future__ import annotations

import atexit
import multiprocessing
import os
import queue
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

LOCAL_CLUSTER = "local"
"""The ``scheduler`` value that starts a Dask ``LocalCluster`` on this machine instead of connecting to one."""


class SerialExecutor(Executor):
    """Runs each task in this process at ``submit`` time: for debugging, profiling and ``workers=0``."""

    def __init__(self):
        self._shutdown = False

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> Future:
        if self._shutdown:
            raise RuntimeError("cannot submit to a SerialExecutor after shutdown")
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as error:  # noqa: BLE001 - delivered through the future like a pool would
            if isinstance(error, KeyboardInterrupt | SystemExit):
                raise
            future.set_exception(error)
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._shutdown = True


class DaskExecutor(Executor):
    """A Dask distributed ``Client``'s executor that also closes the client (and a cluster it started)."""

    def __init__(self, client: Any, cluster: Any = None):
        self.client = client
        self.cluster = cluster
        # pure=False: two submissions of the same call are two runs, never deduplicated by Dask
        self._executor = client.get_executor(pure=False)

    def submit(self, fn: Callable, /, *args: Any, **kwargs: Any) -> Future:
        return self._executor.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._executor.shutdown(wait=wait)
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def worker_context() -> multiprocessing.context.BaseContext:
    """The multiprocessing start method for worker processes: forkserver where available, else spawn."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def make_executor(workers: int | None = None, scheduler: str | None = None,
                  connect_timeout: float = 10.0) -> Executor:
    """An executor for episodes.

    - ``scheduler=None``: ``workers`` local worker processes (default: the number of CPUs); ``workers=0`` runs
      everything in this process (:class:`SerialExecutor`).
    - ``scheduler="local"``: a Dask ``LocalCluster`` of ``workers`` single-threaded worker processes.
    - ``scheduler="tcp://host:8786"`` (any Dask address): that cluster's workers (start them with
      ``--nthreads 1`` for simulators that allow one instance per process); ``workers`` is ignored. Connecting
      gives up after ``connect_timeout`` seconds.

    Dask needs the optional extra: ``pip install 'pomdpkit[cluster]'``.
    """
    if workers is not None and workers < 0:
        raise ValueError(f"workers must be >= 0 (0 runs in this process), got {workers}")
    if scheduler is None:
        if workers == 0:
            return SerialExecutor()
        return ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1, mp_context=worker_context(),
                                   initializer=start_worker, initargs=(os.getpid(),))
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as error:
        raise ImportError(
            f"--scheduler needs Dask distributed ({error}); install it with: pip install 'pomdpkit[cluster]'"
        ) from None
    if scheduler == LOCAL_CLUSTER:
        # one thread per worker: libsumo (and other simulators) allow one simulation per process
        cluster = LocalCluster(n_workers=max(1, workers or os.cpu_count() or 1), threads_per_worker=1,
                               processes=True, dashboard_address=None)
        return DaskExecutor(Client(cluster), cluster)
    try:
        client = Client(scheduler, timeout=f"{connect_timeout}s")
    except (OSError, TimeoutError) as error:
        raise ConnectionError(
            f"cannot reach the Dask scheduler at {scheduler!r} ({error}); check the address (e.g. "
            f"tcp://host:8786), or use --scheduler {LOCAL_CLUSTER} for a cluster on this machine"
        ) from None
    return DaskExecutor(client)


_interrupted = False  # in a worker process: Ctrl-C has reached it
_in_task = False  # in a worker process: a task is running (between tasks it waits on the pool's queue)


def _interrupt(signum: int, frame: Any) -> None:
    """Stop the running task at once; between tasks only remember it, so the worker waits for the pool's shutdown
    quietly (a KeyboardInterrupt raised there would end the worker with a traceback on the terminal)."""
    global _interrupted
    _interrupted = True
    if _in_task:
        raise KeyboardInterrupt


def start_worker(parent_pid: int) -> None:
    """A local worker process's initializer: exit with the parent (:func:`exit_with_parent`), and after a Ctrl-C
    (SIGINT reaches the whole process group) start no further task, so the run stops within one step instead of
    finishing the tasks already queued to the worker (see :func:`guarded`)."""
    exit_with_parent(parent_pid)
    signal.signal(signal.SIGINT, _interrupt)


def guarded(function: Callable[[Any], Any], task: Any) -> Any:
    """``function(task)``, unless this worker process was interrupted (then KeyboardInterrupt)."""
    global _in_task
    if _interrupted:
        raise KeyboardInterrupt
    _in_task = True
    try:
        return function(task)
    finally:
        _in_task = False


def exit_with_parent(parent_pid: int, interval: float = 1.0) -> None:
    """In a worker process: exit as soon as the process ``parent_pid`` is gone (checked every ``interval`` s).

    A pool's workers otherwise outlive a parent killed with ``kill -9`` and go on with their episodes, whose
    results nobody will read. (Their OS parent is the forkserver, so ``getppid`` cannot tell.)
    """

    def watch() -> None:
        while process_alive(parent_pid):
            time.sleep(interval)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` exists and is not a zombie (a killed process its parent has not reaped yet)."""
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, PermissionError):  # PermissionError: the pid now belongs to another user
        return False
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):  # no /proc (macOS): the signal check is all we have
        return True


class TaskError(RuntimeError):
    """A task failed on a worker; the message names the task, the cause is chained."""


def map_unordered(executor: Executor, function: Callable[[Any], Any], tasks: Iterable[Any],
                  max_pending: int = 64) -> Iterator[tuple[Any, Any]]:
    """Yield ``(task, function(task))`` for every task as each finishes, in completion order.

    At most ``max_pending`` tasks are in flight, so an interruption leaves little queued work to cancel (one on a
    :class:`SerialExecutor`, which runs a task as it is submitted: each result is then yielded as soon as it is
    done). When a task raises, the tasks not yet started are cancelled and :class:`TaskError` is raised naming
    the task.
    """
    if max_pending < 1:
        raise ValueError(f"max_pending must be >= 1, got {max_pending}")
    if isinstance(executor, SerialExecutor):
        max_pending = 1
    remaining = iter(tasks)
    pending: dict[Future, Any] = {}
    # Each future puts itself on ``done`` as it finishes: O(1) a task, where waiting on the whole pending set
    # (``concurrent.futures.wait``) installed a waiter on each of its futures for every task that finished.
    done: queue.SimpleQueue = queue.SimpleQueue()

    def fill() -> None:
        for task in remaining:
            future = executor.submit(guarded, function, task)
            pending[future] = task
            future.add_done_callback(done.put)  # at once when it is done already (a SerialExecutor's)
            if len(pending) >= max_pending:
                return

    try:
        fill()
        while pending:
            future = _next_done(done)
            task = pending.pop(future)
            error = future.exception()
            if isinstance(error, KeyboardInterrupt):  # Ctrl-C reached the workers too: an interruption
                raise KeyboardInterrupt
            if error is not None:
                raise TaskError(f"task {task!r} failed: {type(error).__name__}: {error}") from error
            yield task, future.result()
            fill()
    finally:
        for future in pending:
            future.cancel()


def _next_done(done: queue.SimpleQueue) -> Future:
    """The next finished future; waits in short slices, so that Ctrl-C reaches this thread at once."""
    while True:
        try:
            return done.get(timeout=0.2)
        except queue.Empty:
            continue


_resources: dict[str, tuple[Any, Any]] = {}
_resource_locks: dict[str, threading.Lock] = {}
_registry_lock = threading.Lock()


@contextmanager
def process_resource(slot: str, key: Any, factory: Callable[[], Any]) -> Iterator[Any]:
    """Use this process's object in ``slot``, built by ``factory()`` on first use and reused afterwards.

    The object is rebuilt (the old one ``close()``d) when ``key`` differs from the key it was built for, so a
    slot holds one object at a time: right for simulators that allow one instance per process (libsumo). Uses of
    a slot are serialized by a lock, so threads sharing a worker process take turns. Objects are closed at exit.
    """
    with _registry_lock:
        lock = _resource_locks.setdefault(slot, threading.Lock())
    with lock:
        held = _resources.get(slot)
        if held is None or held[0] != key:
            if held is not None:
                _close(held[1])
                del _resources[slot]
            _resources[slot] = (key, factory())
        yield _resources[slot][1]


def _close(resource: Any) -> None:
    close = getattr(resource, "close", None)
    if close is not None:
        close()


@atexit.register
def _close_all_resources() -> None:
    for _, resource in list(_resources.values()):
        try:
            _close(resource)
        except Exception:  # noqa: BLE001 - best effort at interpreter exit
            pass
    _resources.clear()
