"""Verification rooted in the input: the read-back checks, the exact measure, the
sampling, folds, input planes and the lattice's inverse.

Layer ``checks``: its modules may import base, ``geometry``, ``io``, ``mesh``, ``core``, ``cad``,
``occ_impl`` and ``checks``.
"""
