"""The command line: ``python scripts/bench [--quick] [--repeat N] [--out MD]
[--sections a,b] [--render] [--readme-rows] [--list]``."""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import time
from pathlib import Path

from . import __doc__ as DOC
from .cases import SUMMARY_CONFIG, plan, x
from .common import ROOT
from .document import markdown, update_readme
from .registry import SECTIONS


def parse_sections(text: str) -> list[str]:
    """The comma-separated section names, checked against the registry."""
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in SECTIONS]
    if unknown:
        raise SystemExit(f"unknown section {unknown[0]!r}; choose from {', '.join(SECTIONS)}")
    return names


def write(out: Path, data: dict, json_too: bool = True) -> None:
    """docs/benchmarks.md (and its JSON) from ``data``."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(markdown(data))
    if json_too:
        out.with_suffix(".json").write_text(json.dumps(data, indent=1) + "\n")


def main(argv: list[str] | None = None) -> None:
    paragraphs = DOC.split("\n\n")
    ap = argparse.ArgumentParser(
        prog="python scripts/bench",
        description="\n\n".join(paragraphs[:2]),
        epilog=paragraphs[2],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--quick", action="store_true", help="smaller meshes, fewer repeats")
    ap.add_argument(
        "--repeat", type=int, default=None, help="runs per timed case where a section follows it (default 5, quick 3)"
    )
    ap.add_argument(
        "--out", default=str(ROOT / "docs" / "benchmarks.md"), help="the Markdown written; its JSON beside it"
    )
    ap.add_argument(
        "--sections",
        default=",".join(SECTIONS),
        help=f"comma-separated sections to run ({', '.join(SECTIONS)}); others are kept from the existing JSON",
    )
    ap.add_argument("--render", action="store_true", help="only rewrite the Markdown and README from the JSON")
    ap.add_argument(
        "--readme-rows",
        action="store_true",
        help=f"re-measure only the README summary's rows (methods on its meshes at {x(SUMMARY_CONFIG[1])}), "
        "keeping the others",
    )
    ap.add_argument(
        "--parts",
        metavar="STEM[,STEM]",
        help="re-measure only these parts of the parts section (file stems), keeping its other rows",
    )
    ap.add_argument(
        "--list",
        action="store_true",
        help="print the cases the command would measure (of --sections, or --readme-rows) and run nothing",
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    cases = plan(args.quick)
    repeat = args.repeat or cases.repeat
    names = parse_sections(args.sections)
    if args.list:
        chosen = (
            [("methods", cases.readme_rows)] if args.readme_rows else [(n, SECTIONS[n].cases(cases)) for n in names]
        )
        for name, section_cases in chosen:
            print(f"{name}:")
            for line in SECTIONS[name].plan(section_cases, repeat) or ["(none)"]:
                print(f"  {line}")
        return
    old = out.with_suffix(".json")
    data = json.loads(old.read_text()) if old.exists() else {}
    if args.render:
        write(out, data, json_too=False)
        update_readme(data)
        print(out)
        return
    today = time.strftime("%Y-%m-%d")
    if args.readme_rows:
        methods = SECTIONS["methods"]
        fresh = [r.to_json() for r in methods.run(cases.readme_rows, repeat)]
        keys = {(r["mesh"], tuple(r["points"])) for r in fresh}
        data["methods"] = [r for r in data.get("methods", []) if (r["mesh"], tuple(r["points"])) not in keys] + fresh
        measured = data.setdefault("measured", {})
        rest = measured.get("methods", "").split("; README rows")[0]  # the last date only
        measured["methods"] = f"{rest}; README rows {today}"
        write(out, data)
        update_readme(data)
        print(out)
        return
    if args.parts:
        update_parts(data, cases, tuple(args.parts.split(",")), repeat, today)
        write(out, data)
        update_readme(data)
        print(out)
        return
    data.update(
        {
            "quick": args.quick,
            "repeat": repeat,
            "machine": f"{platform.machine()} {platform.python_implementation()} {platform.python_version()}",
            "date": today,
        }
    )
    for name in names:
        section = SECTIONS[name]
        data[name] = [r.to_json() for r in section.run(section.cases(cases), repeat)]
        data.setdefault("measured", {})[name] = f"{today}{' --quick' if args.quick else ''}"
        write(out, data)
    if not args.quick:
        update_readme(data)
    print(out)


def update_parts(data: dict, cases, stems: tuple[str, ...], repeat: int, today: str) -> None:
    """Re-measure the parts ``stems`` and put their rows in place of the old ones, in the
    section's order (by part, then lattice); the date says which were re-measured."""
    section = SECTIONS["parts"]
    chosen = dataclasses.replace(section.cases(cases), parts=stems)
    fresh = [r.to_json() for r in section.run(chosen, repeat)]
    labels = [label for label, _ in chosen.lattices]
    rows = [r for r in data.get("parts", []) if r["part"] not in stems] + fresh
    data["parts"] = sorted(
        rows, key=lambda r: (r["part"], labels.index(r["lattice"]) if r["lattice"] in labels else 99)
    )
    measured = data.setdefault("measured", {})
    measured["parts"] = f"{measured.get('parts', '')}; {', '.join(stems)} again {today}".lstrip("; ")
