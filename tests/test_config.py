"""Configuration: defaults, validation errors naming file/key/value, and the command's exit code 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from common.config import HeelerConfig, describe, load_config
from common.errors import ConfigError
from tests.conftest import REPO


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


def test_defaults_are_the_documented_astra_robot() -> None:
    cfg = load_config(None)
    assert cfg.camera.width == 640 and cfg.camera.height == 480
    assert cfg.camera.hfov_deg == 60.0 and cfg.camera.vfov_deg == 49.5
    assert cfg.camera.mount_height_m == 1.47
    assert cfg.safety.watchdog_s == 0.3
    assert cfg.zenoh.robot.listen == ("tcp/127.0.0.1:7447",)
    assert cfg.zenoh.workstation.connect == ("tcp/127.0.0.1:7447",)


@pytest.mark.parametrize("name", sorted(p.name for p in (REPO / "configs").glob("*.toml")))
def test_shipped_configs_load(name: str) -> None:
    cfg = load_config(REPO / "configs" / name)
    assert isinstance(cfg, HeelerConfig)


def test_mistyped_key_names_file_key_and_suggestion(tmp_path: Path) -> None:
    p = write(tmp_path, "[base]\nmax_lienar = 0.5\n")
    with pytest.raises(ConfigError) as e:
        load_config(p)
    msg = str(e.value)
    assert str(p) in msg and "base.max_lienar" in msg and "max_linear" in msg and "unknown key" in msg


def test_wrong_type_names_value_and_expected_type(tmp_path: Path) -> None:
    p = write(tmp_path, '[safety]\nwatchdog_s = "fast"\n')
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert 'safety.watchdog_s = "fast": expected a number' in str(e.value)


def test_out_of_range_names_bounds(tmp_path: Path) -> None:
    p = write(tmp_path, "[codecs]\njpeg_quality = 101\n")
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert "codecs.jpeg_quality = 101" in str(e.value) and "<= 100" in str(e.value)


def test_literal_lists_allowed_values(tmp_path: Path) -> None:
    p = write(tmp_path, '[placement]\nperception = "cloud"\n')
    with pytest.raises(ConfigError) as e:
        load_config(p)
    assert '"robot", "workstation"' in str(e.value)


def test_overrides_apply_and_validate() -> None:
    cfg = load_config(None, overrides=["base.max_linear=0.5", 'robot.namespace="bot_b"'])
    assert cfg.base.max_linear == 0.5 and cfg.robot.namespace == "bot_b"
    with pytest.raises(ConfigError, match="--set: base.max_linear = 9"):
        load_config(None, overrides=["base.max_linear=9"])


def test_relative_paths_resolve_against_the_config_file(tmp_path: Path) -> None:
    (tmp_path / "frames").mkdir()
    p = tmp_path / "c.toml"
    p.write_text('[camera_source]\nkind = "folder"\ncolor = "frames"\n')
    assert load_config(p).camera_source.color == (tmp_path / "frames").resolve()


def test_cross_field_check_reports_the_section(tmp_path: Path) -> None:
    p = write(tmp_path, '[camera_source]\nkind = "folder"\n')
    with pytest.raises(ConfigError, match=r"camera_source: kind = \"folder\" needs color"):
        load_config(p)


def test_every_setting_is_documented() -> None:
    rows = describe(HeelerConfig)
    assert len(rows) > 30
    undocumented = [key for key, _default, _allowed, doc in rows if not doc.strip()]
    assert undocumented == []


@pytest.mark.parametrize("text,needle", [
    ("[base]\nmax_lienar = 0.5\n", "base.max_lienar"),
    ('[safety]\nwatchdog_s = "x"\n', "safety.watchdog_s"),
    ("[codecs]\npng_level = 13\n", "codecs.png_level = 13"),
])
def test_command_exits_2_with_one_line_and_no_traceback(tmp_path: Path, text: str, needle: str) -> None:
    p = write(tmp_path, text)
    proc = subprocess.run([sys.executable, "-m", "common.cli", "robot", "--config", str(p)],
                          capture_output=True, text=True, timeout=60, cwd=REPO)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert str(p) in lines[0] and needle in lines[0]
    assert "Traceback" not in proc.stderr


def test_a_partly_given_section_keeps_the_other_defaults_of_its_role() -> None:
    # The robot's endpoints default to router mode; overriding only `listen` must keep that.
    cfg = load_config(None, overrides=['zenoh.robot.listen=["tcp/127.0.0.1:9999"]'])
    assert cfg.zenoh.robot.mode == "router" and cfg.zenoh.robot.listen == ("tcp/127.0.0.1:9999",)
    assert cfg.zenoh.workstation.mode == "client"
