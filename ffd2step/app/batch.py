"""Converting meshes: one file (:func:`convert_file`, what ``ffd2step convert MESH -o
OUT.step`` does) or many at once in worker processes (:func:`convert_many`).

The library never prints: notes and warnings go to a callback, each finished mesh
of a batch to another. Workers are started with the "spawn" method (a forked child
would inherit Open CASCADE's thread pool in an unusable state) and, on Linux, die
with their parent, even when it is killed with SIGKILL.

Owns: one file's conversion (:func:`convert_file`), many in workers
(:func:`convert_many`), the JSON report. Layer ``app``: may import every layer but
``cli``.
"""

from __future__ import annotations

import json
import math
import os
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError, VerificationError
from ..io.meshes import MESH_SUFFIXES
from ..options import CHECK_SAMPLES, Unit

#: The new lattice's shape when neither a lattice file nor the option gives it.
DEFAULT_DEGREE = (2, 2, 2)
DEFAULT_POINTS = (4, 4, 4)
DEFAULT_MARGIN = 0.0
#: Subdivisions for ``--method uniform`` when ``--levels`` is not given.
DEFAULT_LEVELS = 2
#: At most this many open components are named one by one in the notes.
LISTED_OPEN_COMPONENTS = 5
#: prctl's option that sends the process a signal when its parent dies (linux/prctl.h).
PR_SET_PDEATHSIG = 1

#: Exit codes of a mesh's outcome, as the command line uses them.
OK, FAILED, BAD_INPUT, INTERNAL = 0, 1, 2, 3
STATUS = {OK: "ok", FAILED: "failed", BAD_INPUT: "bad input", INTERNAL: "internal error"}

#: failure(exc) -> (code, line): a mesh's exception as its outcome (:func:`.output.failure`).
Failure = Callable[[BaseException], tuple[int, str]]
#: notify(kind, text): a note or warning about a mesh ("note" or "warning", one line).
Notify = Callable[[str, str], None]


def _quiet_progress(stage: str, fraction: float) -> None:
    """The default progress callback: says nothing."""


def _quiet_notify(kind: str, text: str) -> None:
    """The default notes callback: says nothing."""


@dataclass(frozen=True, kw_only=True)
class ConvertOptions:
    """The options of ``convert`` that apply to every mesh.

    lattice : a lattice file used as it is, or None for a new lattice over each
        mesh's box (``degree``, ``points``, ``margin``; None: the defaults), or over
        ``box`` = (origin (3,), lengths (3,)), rotated by ``rotate`` (PyGeM's angles in
        degrees, :func:`make_lattice`), then ``deformations``, pairs (kind, text) as
        :func:`.edits.parse` takes them
    """

    lattice: str | None = None
    degree: tuple[int, int, int] | None = None
    points: tuple[int, int, int] | None = None
    margin: float | None = None
    rotate: tuple[float, float, float] | None = None
    box: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    deformations: tuple[tuple[str, str], ...] = ()
    frames: str = "skew"
    patches: str = "region"
    method: str = "exact"
    levels: int | None = None
    schema: str = "AP214"
    unit: str = Unit.MM
    name: str | None = None
    verify: bool = True
    allow_folded: bool = False
    require_solid: bool = False
    samples: int = CHECK_SAMPLES


@dataclass(frozen=True, kw_only=True)
class MeshOutcome:
    """What became of one mesh.

    code : 0 written and checked, 1 a check failed (the file kept as
        ``NAME.invalid.step`` where it was written), 2 bad input, 3 internal error
    output : the file written (the ``.invalid.step`` one on a failed check), or None
    error : the one-line reason when ``code`` is not 0
    report : the ``--report`` contents, None where the conversion did not get so far
    notes, warnings : what was said about the mesh (open components, non-manifold
        edges, units; crossing triangles, folds), one line each
    """

    mesh: str
    output: str | None
    code: int
    faces: int | None = None
    solids: int | None = None
    seconds: float = 0.0
    error: str | None = None
    report: dict | None = None
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    @property
    def status(self) -> str:
        return STATUS[self.code]

    def as_dict(self) -> dict:
        """The JSON line of ``convert --json``."""
        return {
            "mesh": self.mesh,
            "output": self.output,
            "status": self.status,
            "faces": self.faces,
            "solids": self.solids,
            "seconds": round(self.seconds, 3),
            "error": self.error,
            "notes": list(self.notes),
            "warnings": list(self.warnings),
        }


def strict_json(data, indent: int | None = None) -> str:
    """JSON that any parser takes (RFC 8259 has no Infinity or NaN): a float that is
    not finite (an infinity where a measure means "none", such as the distance to a
    nearest fault where there is none) becomes null."""
    return json.dumps(_finite(data), indent=indent, allow_nan=False)


def _finite(data):
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    if hasattr(data, "dtype") and hasattr(data, "tolist"):  # numpy scalars and arrays
        return _finite(data.tolist())
    return data


#: A part whose bounding-box diagonal is outside this range in millimetres gets a
#: note that its unit may be wrong: 0.1 mm to 100 m.
PLAUSIBLE_SIZE_MM = (0.1, 1e5)


def unit_note(diagonal: float, unit: str) -> str | None:
    """A note where a part of ``diagonal`` (in ``unit``) is implausibly small or large
    for that unit, suggesting the unit its numbers more likely mean."""
    u = Unit(unit)
    size_mm = diagonal * u.millimetres
    lo, hi = PLAUSIBLE_SIZE_MM
    if lo <= size_mm <= hi:
        return None
    others = [v for v in Unit if v is not u and lo <= diagonal * v.millimetres <= hi]
    if others:
        better = " or ".join(f"--unit {v.value} ({diagonal:.3g} {v.value})" for v in others)
        hint = f"if its numbers are not {u.value}, give {better}"
    else:
        hint = "check the mesh's scale"
    size = "small" if size_mm < lo else "large"
    return f"the part is {diagonal:.3g} {u.value} across (its bounding box's diagonal), unusually {size}: {hint}"


def make_lattice(
    mesh,
    *,
    fixed: str | None = None,
    source: str | None = None,
    degree: Sequence[int] | None = None,
    points: Sequence[int] | None = None,
    margin: float | None = None,
    deformations: Iterable[tuple[str, str]] = (),
    rotate: Sequence[float] | None = None,
    box: tuple[Sequence[float], Sequence[float]] | None = None,
):
    """The lattice the options describe: a lattice file's (``fixed`` as it is,
    ``source`` then the deformations; JSON, or PyGeM's ``.prm`` by the suffix) or a
    new one over ``mesh``'s box, or over ``box`` = (origin (3,), lengths (3,)) if given
    (``mesh`` may then be None), rotated by ``rotate`` (PyGeM's angles in degrees
    about x, y, z, about the box's origin corner: :func:`.box_frame.rotated_box`)."""
    from .edits import apply_all, parse

    steps = [parse(kind, text) for kind, text in deformations]
    given = {"degree": degree, "points": points, "margin": margin, "rotate": rotate, "box": box}
    shaped = [f"--{name}" for name, value in given.items() if value is not None]
    if fixed or source:
        if shaped:
            many = len(shaped) > 1
            raise InputError(
                f"{' and '.join(shaped)} {'describe' if many else 'describes'} a new lattice: "
                f"{'they' if many else 'it'} cannot be combined with {'--lattice' if fixed else '--from'}, "
                "which gives the lattice"
            )
        from ..io.lattice_json import read_lattice

        if fixed:
            if steps:
                raise InputError(
                    "--lattice cannot be combined with deformation options (deform the file's lattice first: "
                    "ffd2step lattice --from LATTICE.json -o NEW.json DEFORMATIONS)"
                )
            return read_lattice(fixed)
        return apply_all(read_lattice(source), steps)
    shape = (
        tuple(degree or DEFAULT_DEGREE),
        tuple(points or DEFAULT_POINTS),
        DEFAULT_MARGIN if margin is None else margin,
    )
    if rotate is None and box is None:
        from .api import default_lattice

        return apply_all(default_lattice(mesh, *shape), steps)
    import numpy as np

    from ..geometry.box_frame import rotated_box
    from ..geometry.lattice import identity_lattice

    used = None if box is not None else mesh.vertices[np.unique(mesh.indices)]
    frame, bounds = rotated_box((0.0, 0.0, 0.0) if rotate is None else rotate, points=used, box=box)
    return apply_all(identity_lattice(bounds, *shape, frame=frame), steps)


def topology_notes(mesh) -> tuple[list[str], list[str]]:
    """What the mesh's open components and its edges of more than two polygons become:
    (notes on open components, notes on edges shared by bodies touching there and on
    edges where polygons stay unpaired, :func:`.shells.radial_pairs`)."""
    import numpy as np

    from ..geometry import polygons as pg

    edges = pg.directed_edges(mesh.indices, mesh.offsets)
    _, inverse, count = np.unique(pg.edge_keys(edges, len(mesh.vertices)), return_inverse=True, return_counts=True)
    uses = count[inverse.ravel()]  # per corner: how many polygons its edge has
    component = mesh.component[pg.polygon_of_corner(mesh.offsets)]
    boundary = np.bincount(component[uses == 1], minlength=mesh.closed.size)
    notes: list[str] = []
    open_components = np.nonzero(~mesh.closed)[0].tolist()
    for c in open_components[:LISTED_OPEN_COMPONENTS]:
        b = int(boundary[c])
        if b:
            why = f"{b} boundary edge{'s' if b != 1 else ''}"
        else:
            why = "no boundary edge, but not every edge joins two of its polygons in opposite directions"
        notes.append(f"component {c} is open: {why}, it becomes a shell, not a solid")
    rest = open_components[LISTED_OPEN_COMPONENTS:]
    if rest:
        notes.append(
            f"{len(rest)} more components are open ({int(boundary[rest].sum())} boundary edges): "
            "each becomes a shell, not a solid"
        )
    shared = []
    touching = mesh.report.touching_edges
    if touching:
        shared.append(
            f"{touching} edge{'s have' if touching != 1 else ' has'} more than two polygons, paired about "
            "the edge (bodies, or shells of one body, touching there): each stays a shell of its own"
        )
    loose = mesh.report.unpaired_edges
    if loose:
        shared.append(
            f"{loose} edge{'s are' if loose != 1 else ' is'} shared by more than two polygons (non-manifold): "
            "the components meeting there stay separate"
        )
    return notes, shared


def convert_file(
    mesh_path: str | os.PathLike,
    output: str | os.PathLike,
    options: ConvertOptions,
    *,
    report_path: str | os.PathLike | None = None,
    progress: Callable[[str, float], None] = _quiet_progress,
    notify: Notify = _quiet_notify,
) -> MeshOutcome:
    """Convert one mesh file to ``output`` (and its report to ``report_path``, both
    or neither), as ``ffd2step convert`` does. A failed check or ``require_solid``
    returns code 1 (the file kept as ``NAME.invalid.step``); bad input raises.
    The caller has checked the paths (:func:`.atomic.check_writable`)."""
    from ..checks.verify import failure_text, invalid_path
    from ..io.atomic import OutputSet
    from ..mesh.clean import load
    from . import api

    t0 = time.perf_counter()
    progress("reading mesh", 0.0)  # before the library's own first stage
    mesh = load(mesh_path, unit=options.unit)
    open_notes, shared_notes = topology_notes(mesh)
    size_note = unit_note(mesh.diagonal, options.unit)
    # in the mesh's report, so that the report's notes hold them too
    mesh.report.notes.extend(open_notes + shared_notes + ([size_note] if size_note else []))
    lattice = make_lattice(
        mesh,
        fixed=options.lattice,
        degree=options.degree,
        points=options.points,
        margin=options.margin,
        deformations=options.deformations,
        rotate=options.rotate,
        box=options.box,
    )
    result = api.convert(
        mesh,
        lattice,
        frames=options.frames,
        patches=options.patches,
        method=options.method,
        levels=DEFAULT_LEVELS if options.levels is None else options.levels,
        name=options.name or Path(mesh_path).stem,
        progress=progress,
    )
    notes, warnings = list(mesh.report.notes), []
    if result.input_self_intersections:
        warnings.append(
            f"the input mesh intersects itself ({result.input_self_intersections} pairs of "
            "triangles cross); so does the result, and CAD checks (FreeCAD's check(True)) will say so"
        )
    crossing = result.output_self_intersections
    if crossing and crossing > result.input_self_intersections:
        warnings.append(
            f"the result intersects itself ({crossing} pairs of its flat triangles cross"
            + (f", {result.input_self_intersections} pairs in the input" if result.input_self_intersections else "")
            + f"): --method {options.method} moves the vertices only, and CAD checks (FreeCAD's check(True)) "
            "will say so; --method exact follows the deformation"
        )
    if result.folded and (options.allow_folded or not options.verify):
        warnings.append(
            f"the lattice folds the mesh over (Jacobian determinant down to "
            f"{result.fold_min_jacobian:.3g}); the result intersects itself"
        )
    for note in notes:  # once the input is known to convert: a refused input gets its error only
        notify("note", note)
    for warning in warnings:
        notify("warning", warning)
    out = Path(output)
    invalid = invalid_path(out)
    failure = None
    with OutputSet() as outputs:
        # the library writes, checks and names the file inside a temporary directory
        # beside the target; it and the report are renamed together at the end
        step = outputs.directory(out, ".tmp.step") / out.name
        try:
            check = result.write_step(
                step,
                schema=options.schema,
                unit=options.unit,
                verify=options.verify,
                samples=options.samples,
                allow_folded=options.allow_folded,
                progress=progress,
            )
        except VerificationError as exc:
            check = result.check
            failure = f"verification failed: {failure_text(out, exc.failures)}"
            step = invalid_path(step)
        stats = result.statistics()
        solid_each = bool(mesh.closed.all()) and not mesh.overlap.any() and stats["solids"] == mesh.solid_count
        if failure is None and options.require_solid and not solid_each:
            overlapping = mesh.overlap.nonzero()[0].tolist()
            why = "; ".join(open_notes) or (
                f"components {', '.join(map(str, overlapping))} are bodies that overlap"
                if overlapping
                else f"{stats['solids']} solids for {mesh.solid_count} closed bodies"
            )
            failure = f"--require-solid: {out}: not one closed solid per component ({why})"
        total = time.perf_counter() - t0
        stats["timings_s"]["total"] = total
        step_bytes = step.stat().st_size if step.exists() else None
        report = {
            **stats,
            "valid": None if check is None else check.valid,
            "max_deviation": None if check is None else check.max_deviation,
            "bbox_diagonal": result.core.image_diagonal,
            "step_bytes": step_bytes,
            "checks": None if check is None else check.as_dict(),
            "warnings": warnings,
            "verified": failure is None and check is not None,
            "solid_per_component": solid_each,
            "frames": options.frames,
            "schema": options.schema,
            "unit": options.unit,
            "lattice": {
                "degree": list((result.user_lattice or result.lattice).degree),
                "points": list((result.user_lattice or result.lattice).counts),
                "folded": result.folded,
                "on_the_mesh": None if result.health is None else result.health.as_dict(),
            },
        }
        written = None
        if step.exists():
            written = out if failure is None else invalid
            outputs.move(step, written)
        if report_path:
            try:
                outputs.file(report_path).write_text(strict_json(report, indent=1) + "\n")
            except OSError as exc:
                raise InputError(
                    f"{report_path}: cannot write the report ({exc.strerror}); {out} is not written either"
                ) from None
        outputs.commit()
    if failure is not None and written is not None:
        failure += f"; kept as {invalid}"
    return MeshOutcome(
        mesh=str(mesh_path),
        output=None if written is None else str(written),
        code=OK if failure is None else FAILED,
        faces=stats["faces"],
        solids=stats["solids"],
        seconds=total,
        error=failure,
        report=report,
        notes=tuple(notes),
        warnings=tuple(warnings),
    )


#: True in a worker while it converts a mesh (:func:`_terminated`).
_busy = False


def _terminated(signum, frame):
    """SIGTERM in a worker: interrupt a conversion (its temporaries are removed on the
    way out, then the worker ends); an idle worker ends at once, quietly."""
    if _busy:
        raise KeyboardInterrupt
    os._exit(128 + signum)


class _Fd:
    """A file descriptor handed to a spawned worker: multiprocessing passes it on while
    it starts the process (``reduction.DupFd``), and the worker gets it back."""

    def __init__(self, fd: int):
        self.fd = fd

    def __reduce__(self):
        from multiprocessing.reduction import DupFd

        return _Fd._rebuild, (DupFd(self.fd),)

    @staticmethod
    def _rebuild(duplicate) -> _Fd:
        return _Fd(duplicate.detach())


def _worker_init(parent: int, registry: _Fd | None = None) -> None:
    """In each worker: die with the parent (even on its SIGKILL); leave Ctrl-C and
    SIGHUP to the parent, which stops the workers with SIGTERM (:func:`_terminated`),
    then SIGKILL; announce temporaries where the parent does
    (:func:`.atomic.set_registry`: the supervisor removes them if the worker is killed).

    A parent that died before the prctl sends no signal, and the worker would wait
    for work for ever (its siblings hold the queue open): it ends at once instead."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent:
            os._exit(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C and a closed terminal reach the whole group
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _terminated)
    if registry is not None:
        from ..io import atomic

        atomic.set_registry(registry.fd)


def _convert_job(job: tuple[str, str, str | None, ConvertOptions, Failure]) -> MeshOutcome:
    """One mesh of a batch, in a worker: every failure becomes the outcome."""
    global _busy
    mesh, output, report, options, failure = job
    t0 = time.perf_counter()
    _busy = True
    try:
        return convert_file(mesh, output, options, report_path=report)
    except KeyboardInterrupt:  # the parent stopped the batch: the temporaries are gone by now
        os._exit(128 + signal.SIGTERM)
    except Exception as exc:
        code, line = failure(exc)
        return MeshOutcome(mesh=mesh, output=None, code=code, seconds=time.perf_counter() - t0, error=line)
    finally:
        _busy = False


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


def mesh_files(paths: Iterable[str | os.PathLike]) -> list[Path]:
    """The meshes the arguments name: a file as it is, a directory's mesh files (by
    their suffix, :data:`.meshes.MESH_SUFFIXES`), sorted by name."""
    out: list[Path] = []
    for given in paths:
        path = Path(given)
        if path.is_dir():
            found = sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)
            if not found:
                raise InputError(f"{path}: the directory holds no mesh file ({', '.join(MESH_SUFFIXES)})")
            out.extend(found)
        else:
            out.append(path)
    return out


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


def convert_many(
    jobs: Sequence[tuple[Path, Path, Path | None]],
    options: ConvertOptions,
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

    An interrupt stops every worker: SIGTERM (one in Python code removes its
    temporaries and ends at once), then, after :data:`WORKER_GRACE_S`, SIGKILL (one
    inside a long Open CASCADE call), whose temporaries are removed here
    (:func:`.atomic.sweep` of the jobs' directories). It raises
    :class:`BatchInterrupted`, which names the files the batch wrote: those whose
    outcome arrived, and those a worker committed before it was stopped, whose
    outcome never did (told by the file on disk, not by the worker)."""
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from multiprocessing import get_context

    from ..checks.verify import invalid_path
    from ..io import atomic

    if workers is not None and workers < 1:
        raise InputError(f"-j must be at least 1, not {workers}")
    count = max(1, min(workers or default_jobs(), len(jobs)))
    outcomes: list[MeshOutcome | None] = [None] * len(jobs)
    targets = [(Path(out), invalid_path(out)) for _, out, _ in jobs]
    before = [[_file_state(path) for path in pair] for pair in targets]
    registry = atomic.registry()
    pool = ProcessPoolExecutor(
        max_workers=count,
        mp_context=get_context("spawn"),
        initializer=_worker_init,
        initargs=(os.getpid(), None if registry is None else _Fd(registry)),
    )
    pending: dict = {}

    def finish(future, n: int) -> None:
        try:
            outcome = future.result()
        except Exception as exc:  # the worker died (out of memory, killed)
            outcome = MeshOutcome(
                mesh=str(jobs[n][0]), output=None, code=INTERNAL, error=f"the worker process ended: {exc}"
            )
        outcomes[n] = outcome
        if on_done is not None:
            on_done(outcome)

    def finish_stopped(future, n: int) -> None:
        """An outcome that arrived while the interrupt was raised: a second interrupt
        (or one from ``on_done``) stops its telling, not its counting."""
        try:
            finish(future, n)
        except KeyboardInterrupt:
            pass

    try:
        for n, (mesh, out, rep) in enumerate(jobs):
            job = (str(mesh), str(out), None if rep is None else str(rep), options, failure)
            pending[pool.submit(_convert_job, job)] = n
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                finish(future, pending.pop(future))
    except BaseException as exc:
        # pool._processes: the worker processes this pool started (no public handle)
        _stop(list((getattr(pool, "_processes", None) or {}).values()))
        pool.shutdown(wait=True, cancel_futures=True)
        places = [Path(p).parent for _, out, rep in jobs for p in (out, rep) if p] + [Path(tempfile.gettempdir())]
        for directory in dict.fromkeys(places):
            atomic.sweep(directory, again=True)  # what the killed workers left
        if not isinstance(exc, KeyboardInterrupt):
            raise
        for future, n in pending.items():  # outcomes that arrived while the interrupt was raised
            if future.done() and not future.cancelled() and future.exception() is None:
                finish_stopped(future, n)
        signum = getattr(exc, "signum", signal.SIGINT)
        raise BatchInterrupted(_written_files(outcomes, targets, before), signum) from None
    pool.shutdown(wait=True)
    return [o for o in outcomes if o is not None]
