"""Every option's default is the one of :class:`ffd2step.settings.Settings`: the
library's keyword arguments and the command line's defaults and help agree with it."""

import dataclasses
import inspect

import pytest

from ffd2step.app import api
from ffd2step.cli.commands import _settings
from ffd2step.cli.parser import build_parser
from ffd2step.geometry.lattice import identity_lattice
from ffd2step.settings import DEFAULTS, FrameKind, Method, PatchMode, Schema, Settings, Unit


def test_settings_take_strings_as_their_enums_and_are_frozen():
    s = Settings(frames="paper", patches="box", method="uniform", schema="AP242", unit="in", degree=[3, 2, 2])
    assert (s.frames, s.patches, s.method, s.schema, s.unit) == (
        FrameKind.PAPER,
        PatchMode.BOX,
        Method.UNIFORM,
        Schema.AP242,
        Unit.IN,
    )
    assert s.degree == (3, 2, 2)
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.levels = 3
    with pytest.raises(ValueError):
        Settings(frames="crooked")


def test_the_library_defaults_are_the_settings():
    convert = inspect.signature(api.convert).parameters
    for name in ("degree", "points", "frames", "patches", "method", "levels"):
        assert convert[name].default == getattr(DEFAULTS, name), name
    write = inspect.signature(api.Conversion.write_step).parameters
    for name in ("schema", "unit", "verify", "samples", "allow_folded"):
        assert write[name].default == getattr(DEFAULTS, name), name
    lattice = inspect.signature(api.default_lattice).parameters
    assert (lattice["degree"].default, lattice["points"].default, lattice["margin"].default) == (
        DEFAULTS.degree,
        DEFAULTS.points,
        DEFAULTS.margin,
    )
    identity = inspect.signature(identity_lattice).parameters
    assert (identity["degree"].default, identity["counts"].default, identity["margin"].default) == (
        DEFAULTS.degree,
        DEFAULTS.points,
        DEFAULTS.margin,
    )


def test_the_command_line_gives_the_settings_defaults():
    """A convert with no options is the default Settings (but for what it must name);
    its help says the defaults the Settings hold."""
    parser = build_parser()
    args = parser.parse_args(["convert", "m.stl", "-o", "m.step"])
    assert _settings(args) == DEFAULTS
    args = parser.parse_args(["lattice", "m.stl", "-o", "l.json"])
    assert _settings(args) == DEFAULTS
    given = parser.parse_args(["convert", "m.stl", "-o", "m.step", "--degree", "3", "3", "3", "--margin", "0.1"])
    assert _settings(given) == dataclasses.replace(DEFAULTS, degree=(3, 3, 3), margin=0.1, shaped=("degree", "margin"))
    convert = next(a for a in parser._subparsers._group_actions[0].choices["convert"]._actions if a.dest == "degree")
    assert f"default {' '.join(map(str, DEFAULTS.degree))}" in convert.help
