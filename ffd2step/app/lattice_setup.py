"""The lattice a conversion uses, from the options that describe it: a lattice file's
(used as it is, or deformed), or a new one over the mesh's box or a given box,
rotated, then deformed (:func:`make_lattice`).

Owns: :func:`make_lattice` and the new lattice's default shape. Layer ``app``: may
import every layer but ``cli``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from ..errors import InputError

#: The new lattice's shape when neither a lattice file nor the option gives it.
DEFAULT_DEGREE = (2, 2, 2)
DEFAULT_POINTS = (4, 4, 4)
DEFAULT_MARGIN = 0.0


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
