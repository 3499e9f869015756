"""The application: the library API, single-file and batch conversion, the lattice's
edits, its control net and preview.

Layer ``app``: its modules may import every layer but ``cli``.
"""
