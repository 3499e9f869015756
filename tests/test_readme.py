"""The README's Python example runs as written (from a scratch directory)."""

import os
import re

from conftest import ROOT


def test_readme_python_example(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has no Python example"
    code = blocks[0].replace('"samples/', f'"{ROOT}/samples/')
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - our own documentation
    assert (tmp_path / "bracket.step").exists()
    assert namespace["report"].passed
    assert namespace["solid"].is_valid
    assert os.listdir(tmp_path) == ["bracket.step"]
