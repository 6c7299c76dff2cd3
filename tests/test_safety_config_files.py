"""Config files a user gets wrong — not UTF-8, a directory, a huge file, not a file — give exit 2 and one
line naming the file, at once (a 36 MB file used to take 106 s and a Latin-1 one a traceback)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from common.cli import main
from common.config.loader import MAX_FILE_BYTES


def _bad_files(tmp: Path) -> dict[str, tuple[Path, str]]:
    latin1 = tmp / "latin1.toml"
    latin1.write_bytes('[robot]\nnamespace = "r\u00e9bot"\n'.encode("latin-1"))
    folder = tmp / "folder.toml"
    folder.mkdir()
    huge = tmp / "huge.toml"
    with huge.open("w") as fh:  # valid TOML, just far too big: refused before parsing
        fh.write("# filler\n")
        fh.write("x = 1\n" + "".join(f"k{i} = {i}\n" for i in range(MAX_FILE_BYTES // 8)))
    return {
        "not UTF-8": (latin1, "is not UTF-8 text (byte 0xE9 at line 2)"),
        "a directory": (folder, "is a directory"),
        "over 1 MB": (huge, "a config file may have at most 1,000,000"),
        "not a regular file": (Path("/dev/zero"), "is not a regular file"),
    }


@pytest.mark.parametrize("case", ["not UTF-8", "a directory", "over 1 MB", "not a regular file"])
def test_a_bad_config_file_is_exit_2_and_one_line_naming_it(tmp_path, capsys, case):
    path, reason = _bad_files(tmp_path)[case]
    if not path.exists():
        pytest.skip(f"{path} is not on this system")
    t0 = time.perf_counter()
    code = main(["robot", "--config", str(path)])
    took = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith(f"heeler robot: error: {path}: ") and reason in err, err
    assert "Traceback" not in err
    print(f"{case}: {err.strip()} ({took * 1000:.0f} ms)")


def test_a_scenario_file_is_read_the_same_careful_way(tmp_path):
    from common.errors import ConfigError
    from robot_side.sim.scenario import load_scenario

    bad = tmp_path / "s.toml"
    bad.write_bytes(b"name = \"\xff\"\n")
    with pytest.raises(ConfigError, match="is not UTF-8"):
        load_scenario(str(bad))
