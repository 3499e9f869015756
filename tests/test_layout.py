"""The package's layout (docs/design.md, "Layout"): every module imports only from its own
or an earlier layer, the core's stages only from earlier stages, Open CASCADE only in
``occ_impl/``; and every module's docstring names its layer."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import ffd2step

ROOT = Path(ffd2step.__file__).parent

#: The layers in pipeline order. ``base`` is the package's top-level modules (errors,
#: tolerances, settings, sizes, facts): the vocabulary every layer shares.
LAYERS = ("base", "geometry", "io", "mesh", "core", "cad", "step", "occ_impl", "checks", "app", "cli")
#: The core's modules in the order the pipeline runs them (docs/design.md, "Layout").
CORE_STAGES = (
    "local",
    "regions",
    "surface_frames",
    "cutting",
    "loops",
    "faces",
    "surfaces",
    "edges",
    "result",
    "pipeline",
    "baselines",
)
#: The package's face: the public API re-exported, and ``python -m ffd2step``.
FACE = {"ffd2step", "ffd2step.__main__"}


def modules() -> dict[str, Path]:
    """Dotted name -> file, for every module of the package."""
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = ["ffd2step", *path.relative_to(ROOT).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = modules()


def layer(name: str) -> str:
    """The layer of a module of the package (``ffd2step.core.cutting`` -> ``core``)."""
    parts = name.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in LAYERS) else "base"


def imports(name: str) -> list[tuple[int, str, list[str]]]:
    """(line, module, names) of every ``ffd2step`` import of a module, lazy ones too,
    relative ones resolved; ``from . import x`` of a submodule gives that submodule."""
    path = MODULES[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, []) for a in node.names if a.name.split(".")[0] == "ffd2step"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            elif (node.module or "").split(".")[0] == "ffd2step":
                module = node.module
            else:
                continue
            names = [a.name for a in node.names]
            subs = [f"{module}.{n}" for n in names if f"{module}.{n}" in MODULES]
            if subs:
                out += [(node.lineno, s, []) for s in subs]
                names = [n for n in names if f"{module}.{n}" not in MODULES]
                if not names:
                    continue
            out.append((node.lineno, module, names))
    return out


def violations(name: str) -> list[str]:
    """What a module imports against the layer rule."""
    own = layer(name)
    bad = []
    for line, module, names in imports(name):
        where = f"{name}:{line} imports {module}"
        if module == "ffd2step":  # the package's face: only the version, defined before any import there
            if set(names) - {"__version__"}:
                bad.append(f"{where} {names} (only __version__ may come from the package itself)")
            continue
        if module not in MODULES:
            bad.append(f"{where}: no such module")
            continue
        theirs = layer(module)
        if LAYERS.index(theirs) > LAYERS.index(own):
            bad.append(f"{where}: layer {theirs} is after {own}")
        elif own == theirs == "core" and name != "ffd2step.core" and module != "ffd2step.core":
            mine, other = name.split(".")[2], module.split(".")[2]
            if CORE_STAGES.index(other) > CORE_STAGES.index(mine):
                bad.append(f"{where}: core stage {other} runs after {mine}")
    return bad


def test_the_layers_and_the_stages_are_every_module():
    """The lists above name every subpackage and every core module, so no module escapes the rule."""
    packages = {p.name for p in ROOT.iterdir() if (p / "__init__.py").exists()}
    assert packages == set(LAYERS) - {"base"}
    assert {p.stem for p in (ROOT / "core").glob("*.py")} - {"__init__"} == set(CORE_STAGES)


@pytest.mark.parametrize("name", sorted(set(MODULES) - FACE))
def test_a_module_imports_only_its_own_or_earlier_layers(name):
    assert violations(name) == []


def test_the_rule_sees_a_bad_import(tmp_path, monkeypatch):
    """A geometry module importing the core, and a core stage importing a later one, are
    caught (the rule is not vacuous)."""
    for name, text in [
        ("ffd2step.geometry.lattice", "from ..core.local import clamp_to_box\n"),
        ("ffd2step.core.regions", "from .cutting import cut\n"),
        ("ffd2step.mesh.shells", "from .. import convert\n"),
    ]:
        fake = tmp_path / f"{name}.py"
        fake.write_text(text)
        monkeypatch.setitem(MODULES, name, fake)
        assert len(violations(name)) == 1, name


def test_open_cascade_only_in_occ_impl():
    for name, path in MODULES.items():
        if layer(name) == "occ_impl":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                assert not [a.name for a in node.names if a.name.split(".")[0] == "OCP"], name
            elif isinstance(node, ast.ImportFrom) and not node.level:
                assert (node.module or "").split(".")[0] != "OCP", name


@pytest.mark.parametrize("name", sorted(n for n in MODULES if layer(n) != "base" and n not in FACE))
def test_a_module_says_its_layer(name):
    """Every module of a layer says, in its docstring, what it owns and which layer it is in
    (and with it what it may import)."""
    doc = ast.get_docstring(ast.parse(MODULES[name].read_text())) or ""
    assert f"Layer ``{layer(name)}``" in " ".join(doc.split()), name


def test_the_help_and_the_package_load_no_numpy_trimesh_or_open_cascade():
    """``ffd2step --help`` and ``import ffd2step`` cost Python's start-up only: the
    public names are imported when first used, the parser takes its defaults and
    suffixes from pure-Python modules (the help took 0.35 s or more, numpy and the
    whole pipeline imported)."""
    code = (
        "import sys, contextlib, io\n"
        "import ffd2step\n"
        "from ffd2step.cli import commands, supervisor\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        "        commands.main(['--help'])  # what the supervisor's child runs\n"
        "    except SystemExit:\n"
        "        pass\n"
        "print(sorted(m for m in ('numpy', 'trimesh', 'OCP', 'mapbox_earcut') if m in sys.modules))\n"
        "ffd2step.load\n"
        "print('numpy' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["[]", "True"], out


def _texts(tree: ast.AST) -> list[ast.Constant]:
    """The string constants of a module that are not docstrings (f-strings' pieces too)."""
    docs = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant):
                docs.add(id(first.value))
    return [n for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


@pytest.mark.parametrize("name", sorted(n for n in MODULES if layer(n) != "cli"))
def test_the_library_names_no_command_line_option(name):
    """Outside ``cli`` no text names an option: a line names the setting
    (:class:`ffd2step.lines.Line`), the command line says its option there."""
    import re

    flagged = [
        f"{name}:{n.lineno}: {n.value!r}"
        for n in _texts(ast.parse(MODULES[name].read_text()))
        if re.search(r"(^|[\s(])--[a-z]", n.value)
    ]
    assert not flagged, flagged


def test_a_line_says_its_settings_as_options():
    """The report's text names the setting; the command line's, its option."""
    import pickle

    from ffd2step.cli.output import spoken
    from ffd2step.lines import Line, Setting

    line = "failed: " + Line(Setting("require_solid"), ": o.step; ", Setting("unit", "m")) + "; kept"
    assert line == "failed: require_solid: o.step; unit m; kept"
    assert spoken(line) == "failed: --require-solid: o.step; --unit m; kept"
    assert spoken(pickle.loads(pickle.dumps(line))) == spoken(line) and spoken("plain") == "plain"
    assert spoken(Line.joined("; ", ["a", Line(Setting("allow_folded"))])) == "a; --allow-folded"
