"""The README's Python examples run as written, each in a scratch directory."""

import re

import pytest
from conftest import ROOT

import ffd2step

BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)


def run_block(code: str, tmp_path, monkeypatch) -> dict:
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code.replace('"samples/', f'"{ROOT}/samples/'), "README.md", "exec"), namespace)  # noqa: S102
    return namespace


def test_readme_has_examples():
    assert len(BLOCKS) >= 3


def test_api_example(tmp_path, monkeypatch):
    ns = run_block(BLOCKS[0], tmp_path, monkeypatch)
    assert ns["report"].passed and ns["solid"].is_valid
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bracket.step"]


@pytest.mark.parametrize("index, library", [(1, "build123d"), (2, "cadquery")])
def test_library_examples(tmp_path, monkeypatch, index, library):
    """Deform, boolean with a filleted box, export: the exported file reads back valid."""
    ns = run_block(BLOCKS[index], tmp_path, monkeypatch)
    out = next(tmp_path.glob("bracket-*.step"))
    from ffd2step.occ_impl import facts, read_step

    f = facts(read_step(out))
    assert f.valid and f.solids == 1
    solid = ns["part"] if library == "build123d" else ns["part"].val()
    vol = solid.volume if library == "build123d" else solid.Volume()
    original = ffd2step.convert(ns["mesh"], ns["lattice"]).area_volume()[1]
    assert vol != pytest.approx(original, rel=1e-6)  # the boolean changed it
    assert f.volume == pytest.approx(vol, rel=1e-6)
