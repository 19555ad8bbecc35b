"""Where the independent pieces of a run are computed: in this process, or on a Dask cluster.

A run of ``slung-verify`` is made of independent tasks: one per gain file, and inside a file
one per *sample block* of the Monte-Carlo checks (and, in synthesis, one per certified
candidate). An *executor* maps a function over such tasks and returns the results in task
order; :class:`SerialExecutor` runs them here, one after the other, :class:`DaskExecutor` on a
``distributed`` cluster (a :class:`distributed.LocalCluster` of processes on this machine, or an
existing scheduler). The results do not depend on the executor:

1. **Seeds are split by sample block, not by worker.** The ``n`` runs of a Monte-Carlo stage
   are cut into blocks of :data:`BLOCK_SIZE` runs (the last one shorter); block ``i`` draws its
   initial errors from its own generator, seeded by child ``i`` of the stage's
   :class:`numpy.random.SeedSequence` (:func:`sample_blocks`). A child of ``SeedSequence.spawn``
   depends only on the parent and its index, so block ``i`` holds the same samples whatever the
   number of blocks, workers or machines.
2. **Every executor runs the same tasks.** The serial path simulates block by block as well
   (never "all samples in one batch"), so serial and cluster compute the same floating-point
   operations on the same inputs, and the results are reassembled in block order.

Files: on a cluster, each file of a run is one task, and a worker holds one file at a time
(:func:`file_plan`): the files run longest first, their Monte-Carlo blocks in their own worker,
except the last ``workers - 1`` files', which are sub-tasks for the workers that fall idle.

Failures: a task that raises is retried :data:`TASK_RETRIES` times on the cluster (a worker
that dies is replaced by its nanny and its tasks rerun); one that still fails raises
:class:`ShardError` naming the task, which the Monte-Carlo checks turn into an *inconclusive*
row (never a pass). ``KeyboardInterrupt`` cancels the submitted tasks.

Dask is imported lazily (the optional extra ``cluster``): ``import slung_ctrl`` and serial runs
never need it; :func:`dask_available` and :func:`cluster_unavailable` say whether it is there.
"""

from __future__ import annotations

import contextlib
import importlib.util
import itertools
import os
import uuid
from dataclasses import dataclass, field
from typing import Any, Callable, Iterator, Protocol, Sequence

import numpy as np

__all__ = ["BLOCK_SIZE", "TASK_RETRIES", "SCHEDULER_ENV", "STREAMS", "SampleBlock", "sample_blocks", "ShardError",
           "Executor", "SerialExecutor", "DaskExecutor", "dask_available", "cluster_unavailable", "local_cluster",
           "connect", "engine", "worker_executor", "emit", "file_plan"]

#: Runs per Monte-Carlo sample block (the unit of seeding and of distribution); fixed, so the
#: samples never depend on the number of workers. Each block is one simulate call, whose time
#: loop costs ~0.1 ms per step in Python whatever the batch: 8 blocks of 256 runs took 1.5x the
#: time of one batch of 2048 (5 s horizon), 2 blocks of 1024 about 1.07x; the default 2000
#: samples make 2 blocks, 10 000 make 10.
BLOCK_SIZE = 1024
#: Extra attempts of a failed task on the cluster (``distributed``'s ``retries=``).
TASK_RETRIES = 2
#: Environment variable naming an existing Dask scheduler (as ``--scheduler``).
SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
#: Random streams of the Monte-Carlo stages: child ``k`` of ``SeedSequence(seed)`` seeds stage ``k``.
STREAMS = {"inside": 0, "range": 1, "probe": 2}
#: Topic of the progress events that tasks on the cluster send to the client.
PROGRESS_TOPIC = "slung-ctrl-progress"
_INSTALL_HINT = 'install it with `pip install "slung-ctrl[cluster]"` (dask[distributed])'


class ShardError(RuntimeError):
    """A task of an executor failed (after its retries on a cluster); the message names it."""


@dataclass(frozen=True, slots=True, kw_only=True)
class SampleBlock:
    """Runs ``start <= i < stop`` of a Monte-Carlo stage of ``n`` runs, with their own seed.

    Parameters
    ----------
    index : int
        Block number, 0-based.
    start, stop : int
        Global run indices of the block (``stop - start <= BLOCK_SIZE``).
    n : int
        Runs of the whole stage (a block may need to know where it sits, e.g. which runs of the
        stage start on the certified set's boundary).
    seed : numpy.random.SeedSequence
        Child ``index`` of the stage's seed sequence.
    """
    index: int
    start: int
    stop: int
    n: int
    seed: np.random.SeedSequence = field(repr=False)

    def __post_init__(self) -> None:
        if not (0 <= self.start <= self.stop <= self.n):
            raise ValueError(f"`SampleBlock` needs 0 <= start <= stop <= n, got {self.start}, {self.stop}, {self.n}.")

    @property
    def size(self) -> int:
        """Runs in the block, ``stop - start``."""
        return self.stop - self.start

    def rng(self) -> np.random.Generator:
        """A fresh generator of the block's seed (the same draws every time).

        Returns
        -------
        numpy.random.Generator
            ``default_rng(self.seed)``.
        """
        return np.random.default_rng(self.seed)

    def label(self, what: str) -> str:
        """The block's name in messages and progress events.

        Parameters
        ----------
        what : str
            The stage (e.g. ``"Monte-Carlo (inside)"``).

        Returns
        -------
        str
            ``"<what> block <index> (runs <start>-<stop - 1> of <n>)"``.
        """
        return f"{what} block {self.index} (runs {self.start}-{self.stop - 1} of {self.n})"


def sample_blocks(n: int, seed: int, stream: str, *, size: int = BLOCK_SIZE) -> tuple[SampleBlock, ...]:
    """The sample blocks of a stage of ``n`` runs: ``ceil(n / size)`` blocks of ``size`` runs.

    Block ``i`` is seeded by ``SeedSequence(seed).spawn(len(STREAMS))[STREAMS[stream]].spawn(n_blocks)[i]``
    (written as the equal ``SeedSequence(seed, spawn_key=(k, i))``): it depends on ``seed``,
    ``stream`` and ``i`` only.

    Parameters
    ----------
    n : int
        Runs of the stage.
    seed : int
        The stage's seed (the check's ``seed``).
    stream : str
        A key of :data:`STREAMS` (``"inside"``, ``"range"``, ``"probe"``).
    size : int
        Runs per block (default :data:`BLOCK_SIZE`); the last block may be shorter.

    Returns
    -------
    tuple of SampleBlock
        In run order; empty when ``n`` is 0.

    Raises
    ------
    ValueError
        ``stream`` is not a key of :data:`STREAMS`, or ``size`` <= 0.
    """
    if stream not in STREAMS:
        raise ValueError(f"`stream` must be one of {sorted(STREAMS)}, got {stream!r}.")
    if int(size) <= 0:
        raise ValueError(f"`size` must be > 0 runs, got {size!r}.")
    n, size = int(n), int(size)
    n_blocks = -(-n // size)
    parent = np.random.SeedSequence(int(seed), spawn_key=(STREAMS[stream],))
    return tuple(SampleBlock(index=i, start=i * size, stop=min(n, (i + 1) * size), n=n, seed=s)
                 for i, s in enumerate(parent.spawn(n_blocks)))


class Executor(Protocol):
    """``map(fn, items, labels=..., on_done=...)`` -> results in item order; raises :class:`ShardError`.

    A :class:`typing.Protocol`: :class:`SerialExecutor` and :class:`DaskExecutor` implement it
    (they subclass it, so its ``map`` documents their arguments once).

    Attributes
    ----------
    workers : int
        Workers the tasks run on (1: in this process).

    Parameters
    ----------
    *args, **kwargs
        None: a protocol is not instantiated (``typing`` gives it a placeholder ``__init__``).
    """

    workers: int

    def map(self, fn: Callable[[Any], Any], items: Sequence[Any], *, labels: Sequence[str],
            on_done: Callable[[int, Any], None] | None = None) -> list:
        """Run ``fn(item)`` for every item; the results in item order.

        Parameters
        ----------
        fn : callable
            ``fn(item)``, the task (picklable for a cluster).
        items : sequence
            One task input each (e.g. the :class:`SampleBlock` of a stage).
        labels : sequence of str
            One name per item, for the error message of a failed task.
        on_done : callable, optional
            ``on_done(i, result)`` as task ``i`` finishes (in completion order on a cluster).

        Returns
        -------
        list
            ``[fn(item) for item in items]``.

        Raises
        ------
        ShardError
            A task raised (on a cluster after its retries); the message names it by its label and
            carries the cause.
        """
        ...


@dataclass(frozen=True, slots=True)
class SerialExecutor(Executor):
    """Every task in this process, in order (the default).

    Attributes
    ----------
    workers : int
        The worker count it reports (default 1, so synthesis computes nothing ahead).
    """

    workers: int = 1

    def map(self, fn, items, *, labels, on_done=None) -> list:
        """Every task in this process, in item order; ``on_done`` is called in item order too."""
        out = []
        for i, item in enumerate(items):
            try:
                r = fn(item)
            except Exception as exc:  # noqa: BLE001 - reported as the task's failure, with its cause
                raise ShardError(f"{labels[i]} failed: {exc.__class__.__name__}: {exc}") from exc
            out.append(r)
            if on_done is not None:
                on_done(i, r)
        return out


_counter = itertools.count()


class DaskExecutor(Executor):
    """Tasks on a ``distributed`` cluster, through ``client`` (or, on a worker, a ``worker_client``).

    Parameters
    ----------
    client : distributed.Client or None
        The client of the driver; None inside a task running on a worker (each :meth:`map`
        then opens ``distributed.worker_client()``, which frees the worker's thread while the
        sub-tasks run).
    workers : int
        Worker processes (for information and for how far synthesis looks ahead).
    retries : int
        Extra attempts of a failed task.
    priority : int
        Scheduler priority (sub-tasks of a file outrank the queued files, so files finish in turn).
    """

    def __init__(self, client: Any = None, *, workers: int = 1, retries: int = TASK_RETRIES, priority: int = 0):
        self.client = client
        self.workers = max(1, int(workers))
        self.retries = int(retries)
        self.priority = int(priority)

    @contextlib.contextmanager
    def _client(self) -> Iterator[Any]:
        if self.client is not None:
            yield self.client
            return
        from distributed import worker_client

        with worker_client() as c:
            yield c

    def map(self, fn, items, *, labels, on_done=None) -> list:
        """Submit every task to the cluster; the results in item order, ``on_done`` in completion order.

        Each task has a unique key (never cached), ``retries`` and ``priority``; an interrupt or a
        failed task cancels the tasks still queued.
        """
        from distributed import as_completed

        items = list(items)
        out: list = [None] * len(items)
        if not items:
            return out
        tag = f"{getattr(fn, '__name__', 'task')}-{os.getpid()}-{next(_counter)}-{uuid.uuid4().hex[:8]}"
        with self._client() as c:
            futures = [c.submit(fn, item, key=f"{tag}-{i}", pure=False, retries=self.retries, priority=self.priority)
                       for i, item in enumerate(items)]
            index = {f.key: i for i, f in enumerate(futures)}
            try:
                for fut in as_completed(futures):
                    i = index[fut.key]
                    try:
                        out[i] = fut.result()
                    except Exception as exc:  # noqa: BLE001 - the task's failure, with its cause
                        raise ShardError(f"{labels[i]} failed on the cluster (after {self.retries} retries): "
                                         f"{exc.__class__.__name__}: {exc}") from exc
                    if on_done is not None:
                        on_done(i, out[i])
            except BaseException:
                c.cancel(futures)
                raise
        return out


def dask_available() -> bool:
    """True when ``dask.distributed`` can be imported.

    Returns
    -------
    bool
        Both ``dask`` and ``distributed`` are importable (checked without importing them).
    """
    try:
        return importlib.util.find_spec("distributed") is not None and importlib.util.find_spec("dask") is not None
    except (ImportError, ValueError):
        return False


def cluster_unavailable(option: str) -> str | None:
    """The one-line usage error for ``option`` (--workers > 1, --scheduler) without Dask, else None.

    Parameters
    ----------
    option : str
        The option (or environment variable) that asked for a cluster, named in the message.

    Returns
    -------
    str or None
        The message (how to install the ``cluster`` extra, or run serially); None when Dask is
        available.
    """
    if dask_available():
        return None
    return f"{option} needs Dask, which is not installed: {_INSTALL_HINT}; or run serially without {option}."


def engine(workers: int, scheduler: str | None, environ: dict | None = None) -> tuple[str | None, str | None]:
    """Where a run goes, from ``--workers`` and ``--scheduler``: ``(None, None)`` serial in this
    process, ``("local", None)`` a local cluster of ``workers`` processes, ``(address, None)`` an
    existing scheduler (``scheduler``, else ``$DASK_SCHEDULER_ADDRESS`` unless ``workers`` > 1
    asks for a local one); or ``(None, usage error)``.

    Parameters
    ----------
    workers : int
        ``--workers`` (1: no local cluster).
    scheduler : str or None
        ``--scheduler``, the address of an existing scheduler (``tcp://host:port``).
    environ : dict, optional
        The environment to read :data:`SCHEDULER_ENV` from (default ``os.environ``).

    Returns
    -------
    target : str or None
        ``None`` (serial), ``"local"`` or the scheduler's address.
    error : str or None
        The usage error (both options given, an empty address, Dask missing), else None.
    """
    env = (os.environ if environ is None else environ).get(SCHEDULER_ENV, "").strip()
    if scheduler is not None and workers > 1:
        return None, "--workers and --scheduler exclude each other (an existing cluster has its own workers)."
    if scheduler is not None and not scheduler.strip():
        return None, "--scheduler needs an address (tcp://host:port), got an empty string."
    address = scheduler if scheduler is not None else (None if workers > 1 else env or None)
    if address is None and workers == 1:
        return None, None
    opt = ("--scheduler" if scheduler is not None else f"${SCHEDULER_ENV}") if address else "--workers"
    msg = cluster_unavailable(opt)
    if msg:
        return None, msg
    return (address or "local"), None


#: Dask settings of the local cluster: its event loops' housekeeping at 1-2 s instead of 20 ms
#: (loop tick), 0.5 s (system monitor) and 0.1 s (memory monitor). A worker's loop thread wakes
#: for each and waits for the interpreter lock, which a compiled Monte-Carlo block holds for
#: seconds; a full run of one file in a worker took 8.0 and 7.9 CPU-s with these, 8.1 and 9.1
#: with the defaults, 7.9 and 7.4 in a plain process (2026-12-18, load average ~9 on 2 cores).
#: Only diagnostics depend on them (the unresponsive-loop warning, memory figures; the memory
#: limit is checked once a second).
QUIET_MONITORS = {"distributed.admin.tick.interval": "1s", "distributed.admin.system-monitor.interval": "2s",
                  "distributed.worker.memory.monitor-interval": "1s"}


@contextlib.contextmanager
def local_cluster(workers: int) -> Iterator[Any]:
    """A :class:`distributed.Client` of a fresh ``LocalCluster`` of ``workers`` processes
    (one thread each, loopback only, no dashboard), closed on exit.

    Worker processes are not daemons, so a task may start its own processes (the shell
    certificate's process pool).

    Parameters
    ----------
    workers : int
        Worker processes (one thread each; numba and OpenMP run single-threaded in them).

    Yields
    ------
    distributed.Client
        The client; the cluster and client are closed when the ``with`` block ends.
    """
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set({"distributed.worker.daemon": False, "distributed.admin.system-monitor.gil.enabled": False,
                          "logging.distributed": "error", **QUIET_MONITORS}):
        # one worker process per core: the compiled kernel and BLAS stay single-threaded inside
        # each (numba's default would start a thread per core in every worker)
        cluster = LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None, silence_logs=50,
                               env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"})
        try:
            client = Client(cluster)
            try:
                yield client
            finally:
                client.close()
        finally:
            cluster.close()


@contextlib.contextmanager
def connect(address: str) -> Iterator[Any]:
    """A :class:`distributed.Client` of the existing scheduler at ``address``, closed on exit.

    Parameters
    ----------
    address : str
        The scheduler's address (``tcp://host:port``); connecting times out after 20 s.

    Yields
    ------
    distributed.Client
        The client, closed when the ``with`` block ends.
    """
    from distributed import Client

    client = Client(address, timeout="20s")
    try:
        yield client
    finally:
        client.close()


def file_plan(works: Sequence[float | None], workers: int) -> tuple[dict[int, int], frozenset[int]]:
    """How the files of a run go to a cluster of ``workers``: in which order, and which shard
    their Monte Carlo.

    A file is one task. While at least as many files wait as there are workers, a file runs its
    Monte-Carlo blocks in its own worker, one after the other: each worker then holds one file at
    a time (a task that waits on sub-tasks secedes from its worker's thread, and a second file
    started in that slot would share the process, its interpreter lock, with the first). The last
    ``workers - 1`` files (all of them when there are fewer files than workers) shard their
    blocks over the cluster instead, so that workers freed at the end of the run take the last
    files' blocks rather than wait. The files run longest first (LPT), ties in input order, so the
    run does not end on a long file alone. The numbers do not change: the same blocks, the same
    seeds, reassembled in block order.

    Parameters
    ----------
    works : sequence of float or None
        Each file's relative cost (None: not verified, e.g. it failed to load).
    workers : int
        Worker processes of the cluster.

    Returns
    -------
    rank : dict of int to int
        File index -> its place in the run order (0 first), for the verified files only.
    shard : frozenset of int
        The file indices whose Monte-Carlo blocks are sub-tasks of the cluster.
    """
    order = sorted((i for i, w in enumerate(works) if w is not None), key=lambda i: (-float(works[i]), i))
    rank = {i: r for r, i in enumerate(order)}
    tail = max(0, int(workers) - 1)
    return rank, frozenset(order[len(order) - tail:] if tail else ())


def worker_executor(workers: int = 1) -> DaskExecutor:
    """The executor of a task running on a worker: its sub-tasks go to the same cluster.

    Parameters
    ----------
    workers : int
        The cluster's worker count (default 1; for how far synthesis looks ahead).

    Returns
    -------
    DaskExecutor
        Without a client (each ``map`` opens a ``worker_client``), priority 1 so that a running
        file's sub-tasks outrank the queued files.
    """
    return DaskExecutor(None, workers=workers, priority=1)


def emit(event: dict) -> None:
    """Send a progress event from a task on a worker to the client (dropped outside a worker).

    Parameters
    ----------
    event : dict
        The event (picklable), logged under :data:`PROGRESS_TOPIC` for the client's progress bar.
    """
    try:
        from distributed import get_worker

        get_worker().log_event(PROGRESS_TOPIC, event)
    except (ImportError, ValueError):
        pass
