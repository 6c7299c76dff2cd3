"""Rewrite the figures README.md and docs/*.md quote from a run of bench/all.py.

    python bench/all.py --json OUT.json
    python tools/readme_figures.py OUT.json            # show what would change
    python tools/readme_figures.py OUT.json --write    # rewrite README.md and the docs pages

A quoted figure is ``<!--fig:KEY-->value<!--/fig-->``: KEY is a figure key bench/all.py
reports, the value is shown in the format its bench declares. Keys a page quotes that the run
lacks are listed and left as they are (exit 1).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

README = REPO / "README.md"


def pages() -> list[Path]:
    """README.md and every docs page: the files whose figures are regenerated."""
    return [README, *sorted((REPO / "docs").glob("*.md"))]
MARK = re.compile(r"<!--fig:(?P<key>[\w.\-]+)-->(?P<value>.*?)<!--/fig-->")


def quoted_keys(text: str) -> list[str]:
    """The figure keys ``text`` quotes, in order."""
    return [m.group("key") for m in MARK.finditer(text)]


def rewrite(text: str, figures: dict, formats: dict[str, str]) -> tuple[str, list[str]]:
    """``text`` with every quoted value replaced from ``figures``; and the keys it could not fill."""
    missing: list[str] = []

    def fill(m: re.Match) -> str:
        key = m.group("key")
        if figures.get(key) is None:
            missing.append(key)
            return m.group(0)
        return f"<!--fig:{key}-->{formats.get(key, '{}').format(figures[key])}<!--/fig-->"

    return MARK.sub(fill, text), missing


def main() -> int:
    from bench.all import declared_figures

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="the JSON bench/all.py --json wrote")
    ap.add_argument("--write", action="store_true", help="rewrite README.md and the docs pages")
    args = ap.parse_args()
    figures = json.loads(args.run.read_text())["figures"]
    missing: list[str] = []
    for page in pages():
        text = page.read_text()
        new, lacking = rewrite(text, figures, declared_figures())
        missing += [f"{page.relative_to(REPO)}: {key}" for key in lacking]
        if new == text:
            continue
        if args.write:
            page.write_text(new)
            print(f"rewrote the figures of {page.relative_to(REPO)}")
        else:
            for old_line, new_line in zip(text.splitlines(), new.splitlines()):
                if old_line != new_line:
                    print(f"- {old_line}\n+ {new_line}")
    for key in missing:
        print(f"not in the run: {key}")
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main())
