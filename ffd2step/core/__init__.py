"""The exact core, the paper's Fig. 1, one module a stage in the order they run (local,
regions, surface_frames, cutting, loops, faces, surfaces, edges), the result type,
the pipeline that runs them, and the baselines.

Layer ``core``: its modules may import base, ``geometry``, ``io``, ``mesh`` and the core
stages that run before it.
"""
