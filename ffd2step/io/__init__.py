"""File formats: mesh files in, lattice JSON and PyGeM files, the STEP header's provenance,
whole-or-nothing writes.

Layer ``io``: its modules may import base, ``geometry`` and ``io``.
"""
