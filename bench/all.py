"""Every benchmark at a fixed small size: one table, one JSON, the figures README.md quotes.

    python bench/all.py [--json OUT] [--only wire,detector] [--list]

Each registered bench is a script of bench/ run in a process of its own (under ``nice``, with a
timeout) with its fixed small arguments and ``--json``; it writes ``{"figures": {key: value}}``
and declares the keys it reports, with their display format, in a module-level ``FIGURES``
dict. A bench that fails, or reports a figure it did not declare or not one it did, fails the
run (exit 1), so a key README.md quotes always means what the bench measured.

README.md quotes a figure as ``<!--fig:KEY-->value<!--/fig-->``; tests/test_bench_figures.py
checks that every quoted key is declared here, and ``python tools/readme_figures.py OUT --write``
rewrites every quoted value from a run's JSON.

Adding a bench is one line in BENCHES: its name, its script and its fixed small arguments.
The whole run stays under 10 minutes on two cores.
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))


@dataclass(frozen=True)
class Bench:
    """One registered bench: ``python bench/<script> <args> --json OUT``."""

    name: str
    script: str
    args: str = ""
    timeout_s: float = 420.0

    @property
    def module(self) -> str:
        return "bench." + Path(self.script).stem

    def declared(self) -> dict[str, str]:
        """The bench's FIGURES: key → display format."""
        return dict(getattr(importlib.import_module(self.module), "FIGURES"))


BENCHES = [
    Bench("wire", "wire.py", "--frames 2000 --rounds 9"),
    Bench("detector", "detector.py", "--frames 20 --rounds 3 --perception-frames 40"),
    Bench("boosting", "boosting.py", "--quick --rounds 7"),
    Bench("identifier", "identifier.py", "--frames 20 --learners 40 --repeat 5"),
    Bench("tud_loop", "tud_loop.py", "--both"),
]

#: Figures of the run itself.
FIGURES = {"all.date": "{}", "all.load_avg": "{:.1f}", "all.cpus": "{:.0f}", "all.seconds": "{:.0f} s"}


def declared_figures() -> dict[str, str]:
    """Every key a full run reports, with its display format."""
    out = dict(FIGURES)
    for bench in BENCHES:
        out.update(bench.declared())
    return out


def run_bench(bench: Bench, folder: Path) -> tuple[dict, str]:
    """(figures, problem) of one bench; problem is "" when it ran and reported exactly what it declares."""
    out = folder / f"{bench.name}.json"
    cmd = ["nice", "-n", "10", sys.executable, str(REPO / "bench" / bench.script), *bench.args.split(), "--json", str(out)]
    print(f"\n=== {bench.name}: {' '.join(cmd[3:])}", flush=True)
    try:
        proc = subprocess.run(cmd, cwd=REPO, timeout=bench.timeout_s)
    except subprocess.TimeoutExpired:
        return {}, f"timed out after {bench.timeout_s:.0f} s"
    if proc.returncode != 0 or not out.is_file():
        return {}, f"exited {proc.returncode}"
    figures = json.loads(out.read_text()).get("figures", {})
    declared = bench.declared()
    missing, extra = sorted(set(declared) - set(figures)), sorted(set(figures) - set(declared))
    problem = "; ".join(p for p in (f"missing {missing}" if missing else "", f"undeclared {extra}" if extra else "") if p)
    return figures, problem


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write every figure (and the run's date and load) here")
    ap.add_argument("--only", help="comma-separated bench names (default: all)")
    ap.add_argument("--list", action="store_true", help="list the benches and the keys they declare, and exit")
    args = ap.parse_args()
    benches = [b for b in BENCHES if not args.only or b.name in args.only.split(",")]
    if args.list:
        for b in benches:
            print(f"{b.name}: bench/{b.script} {b.args}")
            for key in b.declared():
                print(f"  {key}")
        return 0
    t0, load0 = time.monotonic(), os.getloadavg()[0]
    figures: dict = {}
    problems: dict[str, str] = {}
    formats = dict(FIGURES)
    with tempfile.TemporaryDirectory() as tmp:
        for bench in benches:
            got, problem = run_bench(bench, Path(tmp))
            figures.update(got)
            formats.update(bench.declared())
            if problem:
                problems[bench.name] = problem
    figures.update({"all.date": datetime.datetime.now().astimezone().isoformat(timespec="minutes"),
                    "all.load_avg": (load0 + os.getloadavg()[0]) / 2, "all.cpus": os.cpu_count(),
                    "all.seconds": time.monotonic() - t0})
    print(f"\n{'figure':<52}{'value':>16}")
    for key in sorted(figures):
        value = figures[key]
        shown = formats.get(key, "{}").format(value) if value is not None else "-"
        print(f"{key:<52}{shown:>16}")
    for name, problem in problems.items():
        print(f"FAILED {name}: {problem}")
    if args.json:
        args.json.write_text(json.dumps({"figures": figures, "problems": problems,
                                         "machine": platform.platform()}, indent=2, default=float))
        print(f"wrote {args.json}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
