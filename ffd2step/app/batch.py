"""Converting many meshes at once in worker processes (:func:`convert_many`), each as
one file is (:func:`.conversion.convert_file`).

The library never prints: each finished mesh of a batch goes to a callback. Workers
are started with the "spawn" method (a forked child would inherit Open CASCADE's
thread pool in an unusable state) and, on Linux, die with their parent, even when it
is killed with SIGKILL.

Owns: :func:`convert_many`, the plan of a batch's outputs, its workers and how they
stop. Layer ``app``: may import every layer but ``cli``.
"""

from __future__ import annotations

import os
import signal
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

from ..errors import ExitCode, InputError
from ..io.meshes import MESH_SUFFIXES
from ..io.suffixes import CAD_SUFFIXES
from ..settings import Settings
from . import workers as worker_processes
from .conversion import MeshOutcome, convert_file

#: failure(exc) -> (code, line): a mesh's exception as its outcome (:func:`.output.failure`).
Failure = Callable[[BaseException], tuple[int, str]]


def _convert_job(job: tuple[str, str, str | None, Settings, Failure]) -> MeshOutcome:
    """One mesh of a batch, in a worker: every failure becomes the outcome."""
    mesh, output, report, settings, failure = job
    t0 = time.perf_counter()
    try:
        with worker_processes.busy():
            return convert_file(mesh, output, settings, report_path=report)
    except KeyboardInterrupt:  # the parent stopped the batch: the temporaries are gone by now
        os._exit(128 + signal.SIGTERM)
    except Exception as exc:
        code, line = failure(exc)
        return MeshOutcome(mesh=mesh, output=None, code=code, seconds=time.perf_counter() - t0, error=line)


class BatchInterrupted(KeyboardInterrupt):
    """An interrupt stopped a batch (:func:`convert_many`).

    written : the files of the batch on disk once every worker has stopped (STEP
        files, ``.invalid.step`` ones among them), in the order of the jobs
    signum : the signal that stopped it (SIGINT for a plain KeyboardInterrupt)
    """

    def __init__(self, written: Sequence[Path], signum: int = signal.SIGINT):
        super().__init__()
        self.written = tuple(written)
        self.signum = signum


def _file_state(path: Path) -> tuple[int, int, int, int] | None:
    """What tells a file from the one that was there before: (device, inode, size,
    mtime in ns), or None where there is no file."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


def _written_files(
    outcomes: Sequence[MeshOutcome | None],
    targets: Sequence[tuple[Path, Path]],
    before: Sequence[Sequence[tuple[int, int, int, int] | None]],
) -> list[Path]:
    """The file each job of a stopped batch wrote, if any: the output its outcome
    names, or, where no outcome arrived, the one of its targets (``NAME.step``,
    ``NAME.invalid.step``) that is not the file ``before`` saw (:func:`_file_state`)."""
    written = []
    for outcome, pair, states in zip(outcomes, targets, before):
        for path, state in zip(pair, states):
            if outcome is not None:
                new = outcome.output == str(path)
            else:  # a worker may have stopped after its commit, before its outcome was sent
                new = _file_state(path) not in (None, state)
            if new:
                written.append(path)
                break
    return written


#: Seconds a worker has to end after SIGTERM before it is killed: one in Python code
#: ends at once; one inside a long Open CASCADE call cannot run its handler until the
#: call returns (tens of seconds on a large part).
WORKER_GRACE_S = 0.25


def _stop(processes) -> None:
    """SIGTERM every live worker, then SIGKILL those still there after the grace; all
    are reaped on return (so that their temporaries can be told from a live owner's)."""
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    deadline = time.monotonic() + WORKER_GRACE_S
    for proc in processes:
        proc.join(max(0.0, deadline - time.monotonic()))
    for proc in processes:
        if proc.is_alive():
            proc.kill()
    for proc in processes:
        proc.join()


def default_jobs() -> int:
    """The number of cores this process may run on."""
    count = getattr(os, "process_cpu_count", None)
    if count is not None:
        return count() or 1
    try:
        return len(os.sched_getaffinity(0)) or 1
    except AttributeError:
        return os.cpu_count() or 1


def _directory(path: Path) -> tuple[list[Path], list[Path]]:
    """(taken, left out) of a directory's files, each sorted by name: its mesh files
    (by their suffix, :data:`.suffixes.MESH_SUFFIXES`) and its CAD files
    (:data:`.suffixes.CAD_SUFFIXES`) left out, or where it holds no mesh its CAD
    files (a directory of meshes may also hold the STEP files converted from them)."""
    files = [p for p in path.iterdir() if p.is_file()]
    meshes = sorted(p for p in files if p.suffix.lower() in MESH_SUFFIXES)
    parts = sorted(p for p in files if p.suffix.lower() in CAD_SUFFIXES)
    return (meshes, parts) if meshes else (parts, [])


def mesh_files(paths: Iterable[str | os.PathLike]) -> list[Path]:
    """The meshes and CAD parts the arguments name: a file as it is; a directory's
    as :func:`_directory` takes them."""
    out: list[Path] = []
    for given in paths:
        path = Path(given)
        if path.is_dir():
            found = _directory(path)[0]
            if not found:
                raise InputError(
                    f"{path}: the directory holds no mesh file ({', '.join(MESH_SUFFIXES)}) and no CAD file"
                    f" ({', '.join(CAD_SUFFIXES)})"
                )
            out.extend(found)
        else:
            out.append(path)
    return out


def left_out(paths: Iterable[str | os.PathLike]) -> list[Path]:
    """The CAD files of the directories among ``paths`` that :func:`mesh_files` leaves
    out (the directory holds meshes), sorted by name."""
    return [p for given in paths if Path(given).is_dir() for p in _directory(Path(given))[1]]


def plan(
    meshes: Sequence[Path], out_dir: str | os.PathLike, *, reports: bool = False
) -> list[tuple[Path, Path, Path | None]]:
    """(mesh, OUT_DIR/<stem>.step, OUT_DIR/<stem>.json or None) per mesh; refuses an
    output directory that is not one and two meshes of one stem."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        raise InputError(f"{out_dir}: -o must name an existing directory when converting several meshes")
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise InputError(f"{out_dir}: the output directory is not writable")
    seen: dict[str, Path] = {}
    for mesh in meshes:
        if mesh.stem in seen:
            raise InputError(
                f"{seen[mesh.stem]} and {mesh}: both would be written to {out_dir / (mesh.stem + '.step')}"
            )
        seen[mesh.stem] = mesh
    return [(m, out_dir / f"{m.stem}.step", out_dir / f"{m.stem}.json" if reports else None) for m in meshes]


def _stop_pool(run: _Run, jobs: Sequence[tuple[Path, Path, Path | None]]) -> None:
    """Stop every worker of ``run``'s pool (:func:`_stop`) and remove what the killed
    ones left in the jobs' directories and the temporary one."""
    from ..io import atomic

    run.seen()
    _stop(list(run.processes.values()))
    run.pool.shutdown(wait=True, cancel_futures=True)
    places = [Path(p).parent for _, out, rep in jobs for p in (out, rep) if p] + [Path(tempfile.gettempdir())]
    for directory in dict.fromkeys(places):
        atomic.sweep(directory, again=True)  # what the killed workers left


def _ended(process) -> str:
    """How a worker process ended, in words ("SIGSEGV", "exit code 1")."""
    code = process.exitcode
    if code is None:
        return "still running"
    if code < 0:
        try:
            return signal.Signals(-code).name
        except ValueError:
            return f"signal {-code}"
    return f"exit code {code}"


class _Run:
    """One pool of workers over some of a batch's jobs (:func:`convert_many`): the
    futures not yet heard of, and every worker process the pool started."""

    def __init__(self, count: int):
        self.pool = worker_processes.pool(count)
        self.pending: dict = {}
        self.processes: dict = {}

    def seen(self) -> None:
        # pool._processes: the worker processes this pool started (no public handle);
        # kept here too, since a broken pool forgets them
        self.processes.update(getattr(self.pool, "_processes", None) or {})


def _crashed(mesh, run: _Run, how: str) -> MeshOutcome:
    """The outcome of the job that killed its worker (the only one of ``run``'s pool)."""
    ended = ", ".join(_ended(p) for p in run.processes.values()) or "unknown"
    return MeshOutcome(
        mesh=str(mesh),
        output=None,
        code=ExitCode.INTERNAL,
        error=f"the worker process converting it ended ({ended}), {how}",
    )


def convert_many(
    jobs: Sequence[tuple[Path, Path, Path | None]],
    settings: Settings,
    *,
    workers: int | None = None,
    on_done: Callable[[MeshOutcome], None] | None = None,
    failure: Failure,
) -> list[MeshOutcome]:
    """Convert each (mesh, output, report or None) of ``jobs`` (:func:`plan`) in up to
    ``workers`` processes at once (default: :func:`default_jobs`); ``on_done`` hears
    of each mesh as it finishes; ``failure`` makes a mesh's exception its outcome's
    code and line (the command line's map, :func:`.output.failure`: a module-level
    function, which a worker imports by name). Returns the outcomes in the order of
    ``jobs``.

    A worker that dies (a crash in Open CASCADE, out of memory, killed) breaks its
    pool, and every job not yet done with it. The jobs its workers were running are
    among the first ``workers`` of those (a pool hands its jobs out in the order
    given, so every job before a running one is done or running): each is run again
    alone, in a pool of its own, and one that breaks that too is the one that killed
    its worker (an internal-error outcome saying how it ended); with one worker the
    first is that one at once. The jobs after them, which had not started, go on in a
    new pool.

    An interrupt stops every worker: SIGTERM (one in Python code removes its
    temporaries and ends at once), then, after :data:`WORKER_GRACE_S`, SIGKILL (one
    inside a long Open CASCADE call), whose temporaries are removed here
    (:func:`.atomic.sweep` of the jobs' directories). It raises
    :class:`BatchInterrupted`, which names the files the batch wrote: those whose
    outcome arrived, and those a worker committed before it was stopped, whose
    outcome never did (told by the file on disk, not by the worker)."""
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    from ..checks.verify import invalid_path

    if workers is not None and workers < 1:
        raise InputError(f"the number of workers must be at least 1, not {workers}")
    count = max(1, min(workers or default_jobs(), len(jobs)))
    outcomes: list[MeshOutcome | None] = [None] * len(jobs)
    targets = [(Path(out), invalid_path(out)) for _, out, _ in jobs]
    before = [[_file_state(path) for path in pair] for pair in targets]
    run: _Run | None = None

    def tell(n: int, outcome: MeshOutcome) -> None:
        outcomes[n] = outcome
        if on_done is not None:
            on_done(outcome)

    def finish(future, n: int) -> bool:
        """Tell job ``n``'s outcome; False where its pool broke before it was done."""
        try:
            outcome = future.result()
        except BrokenProcessPool:
            return False
        except Exception as exc:  # the job's result did not come back
            outcome = MeshOutcome(
                mesh=str(jobs[n][0]), output=None, code=ExitCode.INTERNAL, error=f"the worker process ended: {exc}"
            )
        tell(n, outcome)
        return True

    def finish_stopped(future, n: int) -> None:
        """An outcome that arrived while the interrupt was raised: a second interrupt
        (or one from ``on_done``) stops its telling, not its counting."""
        try:
            finish(future, n)
        except KeyboardInterrupt:
            pass

    def in_pool(indices: list[int], size: int) -> list[int]:
        """Run ``indices`` in a pool of ``size`` workers; the jobs its breaking left
        undone, in order (none where it did not break)."""
        nonlocal run
        run = _Run(size)
        undone = []
        for k, n in enumerate(indices):
            mesh, out, rep = jobs[n]
            job = (str(mesh), str(out), None if rep is None else str(rep), settings, failure)
            try:
                run.pending[run.pool.submit(_convert_job, job)] = n
            except BrokenProcessPool:  # broken while the jobs were still being handed in
                undone += indices[k:]
                break
            run.seen()
        while run.pending:
            finished, _ = wait(run.pending, return_when=FIRST_COMPLETED)
            run.seen()
            for future in finished:
                n = run.pending.pop(future)
                if not finish(future, n):
                    undone.append(n)
        run.pool.shutdown(wait=True)
        return sorted(undone)

    try:
        todo = list(range(len(jobs)))
        while todo:
            size = min(count, len(todo))
            undone = in_pool(todo, size)
            suspects, todo = undone[:size], undone[size:]
            if size == 1 and suspects:  # it ran alone already: it is the one
                tell(suspects[0], _crashed(jobs[suspects[0]][0], run, "alone"))
                continue
            for n in suspects:  # alone, each: only the one that killed its worker breaks again
                if in_pool([n], 1):
                    tell(n, _crashed(jobs[n][0], run, "twice, once beside others and once alone"))
    except BaseException as exc:
        if run is not None:
            _stop_pool(run, jobs)
        if not isinstance(exc, KeyboardInterrupt):
            raise
        for future, n in (run.pending if run is not None else {}).items():  # arrived while the interrupt was raised
            if future.done() and not future.cancelled() and future.exception() is None:
                finish_stopped(future, n)
        signum = getattr(exc, "signum", signal.SIGINT)
        raise BatchInterrupted(_written_files(outcomes, targets, before), signum) from None
    return [o for o in outcomes if o is not None]
