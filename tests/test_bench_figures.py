"""The figures README.md quotes name keys the benches report; bench/all.py holds benches to what they declare."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from bench.all import BENCHES, Bench, declared_figures, run_bench
from tools.readme_figures import pages, quoted_keys, rewrite

REPO = Path(__file__).resolve().parent.parent


def test_every_figure_the_readme_quotes_is_a_key_bench_all_reports() -> None:
    assert quoted_keys((REPO / "README.md").read_text()), "README.md quotes no figure with its key"
    declared = set(declared_figures())
    for page in pages():
        text = page.read_text()
        quoted = quoted_keys(text)
        assert text.count("<!--fig:") == text.count("<!--/fig-->") == len(quoted), f"{page}: a marker is not closed"
        unknown = sorted(set(quoted) - declared)
        assert unknown == [], f"{page.name} quotes keys no registered bench declares: {unknown}"


def test_registered_benches_are_scripts_with_a_json_option() -> None:
    for bench in BENCHES:
        script = REPO / "bench" / bench.script
        assert script.is_file(), bench
        assert "--json" in script.read_text(), f"{bench.script} has no --json option"
        assert bench.declared(), f"{bench.script} declares no FIGURES"


def test_rewrite_fills_values_in_the_declared_format_and_reports_missing_keys() -> None:
    text = "ratio <!--fig:a.ratio-->1.0×<!--/fig--> and <!--fig:a.ms-->?<!--/fig--> |"
    new, missing = rewrite(text, {"a.ratio": 10.94}, {"a.ratio": "{:.1f}×"})
    assert new == "ratio <!--fig:a.ratio-->10.9×<!--/fig--> and <!--fig:a.ms-->?<!--/fig--> |"
    assert missing == ["a.ms"]


def test_a_bench_reporting_other_keys_than_it_declares_fails_the_run(tmp_path: Path, monkeypatch) -> None:
    script = REPO / "bench" / "_figures_probe.py"
    script.write_text("import json, sys\nFIGURES = {'probe.a': '{}', 'probe.b': '{}'}\n"
                      "if __name__ == '__main__':\n"
                      "    out = sys.argv[sys.argv.index('--json') + 1]\n"
                      "    json.dump({'figures': {'probe.a': 1, 'probe.c': 2}}, open(out, 'w'))\n")
    try:
        figures, problem = run_bench(Bench("probe", script.name, timeout_s=60), tmp_path)
    finally:
        script.unlink()
    assert figures == {"probe.a": 1, "probe.c": 2}
    assert "missing ['probe.b']" in problem and "undeclared ['probe.c']" in problem


def test_readme_figures_tool_lists_what_a_run_lacks(tmp_path: Path) -> None:
    run = tmp_path / "run.json"
    run.write_text(json.dumps({"figures": {}}))
    proc = subprocess.run([sys.executable, "tools/readme_figures.py", str(run)], cwd=REPO, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 1 and "not in the run:" in proc.stdout
