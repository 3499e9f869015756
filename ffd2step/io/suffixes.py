"""Which file endings are which mesh format's: a fact of the formats the command
line's help names, so pure Python (importing it loads nothing else).

Owns: :data:`MESH_SUFFIXES`, :data:`METRE_SUFFIXES`, :data:`CAD_SUFFIXES`. Layer ``io``: imports nothing.
"""

#: File endings read through trimesh (and .obj, read here to keep its n-gons).
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb", ".gltf")
#: Formats whose lengths are metres by their specification (glTF 2.0, "Coordinate
#: System and Units"); the others carry no unit and are taken as they are.
METRE_SUFFIXES = (".glb", ".gltf")

#: File endings read as CAD parts (B-reps: docs/design.md, "CAD parts"): STEP, IGES, BREP.
CAD_SUFFIXES = (".step", ".stp", ".iges", ".igs", ".brep", ".brp")
