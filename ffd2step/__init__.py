"""ffd2step: exact B-spline free-form deformation of polygon meshes, written as STEP B-reps."""

__version__ = "0.1.0"
