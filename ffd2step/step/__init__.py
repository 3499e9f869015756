"""STEP written directly from the core's arrays, without Open CASCADE
(docs/design.md, "The STEP writer"): the B-rep's topology as arrays
(:mod:`.topology`, which Open CASCADE's B-rep shares) and the ISO 10303-21 text
(:mod:`.text`).

Layer ``step``: may import base, ``geometry``, ``io``, ``mesh``, ``core`` and ``cad``
(numpy only, no Open CASCADE).
"""
