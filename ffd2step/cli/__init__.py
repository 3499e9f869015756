"""The command line: parsing, printing, exit codes, and the supervisor of the entry point.

Layer ``cli``: its modules may import every layer.
"""
