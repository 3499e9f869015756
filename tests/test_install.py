"""The install: one Open CASCADE for ffd2step, build123d and cadquery.

cadquery-ocp and cadquery-ocp-novtk write the same OCP/ folder and the last one pip
installed wins; ``pip check`` cannot see it. cadquery needs the VTK build."""

import importlib.metadata as md
import importlib.util

import pytest


def _version(dist: str) -> str | None:
    try:
        return md.version(dist)
    except md.PackageNotFoundError:
        return None


def test_ocp_is_the_vtk_build_when_cadquery_is_installed():
    if importlib.util.find_spec("cadquery") is None:
        pytest.skip("cadquery is not installed (pip install '.[cad]')")
    try:
        from OCP.IVtkOCC import IVtkOCC_Shape  # noqa: F401  (only the VTK build has it)
    except ImportError as error:
        vtk = _version("cadquery-ocp")
        pytest.fail(
            f"OCP/ holds the no-VTK build (cadquery-ocp-novtk {_version('cadquery-ocp-novtk')} was installed "
            f"after cadquery-ocp {vtk}), so `import cadquery` fails: {error}\n"
            f'Fix: pip install --force-reinstall --no-deps "cadquery-ocp=={vtk}"',
            pytrace=False,
        )


def test_build123d_and_cadquery_both_work():
    import build123d
    import cadquery

    assert cadquery.Workplane().box(1, 1, 1).val().Volume() == pytest.approx(1.0)
    assert build123d.Box(1, 1, 1).volume == pytest.approx(1.0)
