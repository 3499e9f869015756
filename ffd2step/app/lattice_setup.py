"""The lattice a conversion uses, from the options that describe it: a lattice file's
(used as it is, or deformed), or a new one over the mesh's box or a given box,
rotated, then deformed (:func:`make_lattice`).

Owns: :func:`make_lattice`. Layer ``app``: may
import every layer but ``cli``.
"""

from __future__ import annotations

from ..errors import SettingsConflictError
from ..settings import Settings


def make_lattice(mesh, settings: Settings):
    """The lattice the settings describe: a lattice file's (``settings.lattice`` as it
    is, ``settings.source`` then the deformations; JSON, or PyGeM's ``.prm`` by the
    suffix) or a new one over ``mesh``'s box, or over ``settings.box`` = (origin (3,),
    lengths (3,)) if given (``mesh`` may then be None), rotated by ``settings.rotate``
    (PyGeM's angles in degrees about x, y, z, about the box's origin corner:
    :func:`.box_frame.rotated_box`).

    Raises :class:`.errors.SettingsConflictError` where settings that describe a new
    lattice (``settings.shaped``), or deformations of a lattice used as it is, come
    with a lattice file."""
    from .edits import apply_all, parse

    fixed, source, rotate, box = settings.lattice, settings.source, settings.rotate, settings.box
    steps = [parse(kind, text) for kind, text in settings.deformations]
    if fixed or source:
        if settings.shaped:
            raise SettingsConflictError(tuple(settings.shaped), "lattice" if fixed else "source")
        from ..io.lattice_json import read_lattice

        if fixed:
            if steps:
                raise SettingsConflictError(("deformations",), "lattice")
            return read_lattice(fixed)
        return apply_all(read_lattice(source), steps)
    shape = (tuple(settings.degree), tuple(settings.points), settings.margin)
    if rotate is None and box is None:
        from .api import default_lattice

        return apply_all(default_lattice(mesh, *shape), steps)
    import numpy as np

    from ..geometry.box_frame import rotated_box
    from ..geometry.lattice import identity_lattice

    used = None if box is not None else mesh.vertices[np.unique(mesh.indices)]
    frame, bounds = rotated_box((0.0, 0.0, 0.0) if rotate is None else rotate, points=used, box=box)
    return apply_all(identity_lattice(bounds, *shape, frame=frame), steps)
