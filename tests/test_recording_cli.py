"""The recording commands refuse bad input in one line, before they wait for a robot."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from common.config import load_config
from common.errors import ConfigError
from common.keys import BridgeKeys
from common.recording.topics import KeyFilter, TopicResolver, key_patterns, overlapping, parse_types
from tests.conftest import REPO


def _heeler(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "common.cli", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=60)


@pytest.mark.parametrize("args, message", [
    (["record", "-o", "{tmp}"], "exists already"),
    (["record", "-o", "{tmp}/new", "--set", "recording.flush_interval_s=0"], "recording.flush_interval_s"),
    (["record", "-o", "{tmp}/new", "--type", "temp"], 'expected "name=pkg/msg/Type"'),
    (["record", "-o", "{tmp}/new", "--type", "temp=nope/msg/Nothing"], "unknown message type"),
    (["record", "-o", "{tmp}/new", "--compression", "zstd", "--split-size", "-1"], "recording.split_size_mb"),
    (["replay", "{tmp}/missing"], "no such recording"),
    (["bag", "info", "{tmp}/missing"], "no such recording"),
    (["bag", "repair", "{tmp}"], "no .mcap file"),
])
def test_bad_input_ends_the_command_with_one_line(tmp_path: Path, args: list[str], message: str) -> None:
    out = _heeler(*[a.format(tmp=tmp_path) for a in args])
    assert out.returncode == 2 and message in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_keys_resolve_to_recorded_topics_by_the_table_or_the_configured_types() -> None:
    resolver = TopicResolver("robot1", parse_types(["custom/temp=std_msgs/msg/Float32"]))
    assert resolver.resolve("robot1/cmd_vel").ros_name == "/robot1/cmd_vel"
    assert resolver.resolve("robot1/custom/temp").type == "std_msgs/msg/Float32"
    assert resolver.resolve("robot1/mystery") is None and resolver.resolve("robot2/cmd_vel") is None
    assert key_patterns(BridgeKeys(), "robot1", ["camera/**", "/robot2/odom"]) == ["robot1/camera/**", "robot2/odom"]
    assert overlapping(["robot1/camera/**", "robot1/scan"]) is None
    assert overlapping(["robot1/**", "robot1/scan"]) == ("robot1/**", "robot1/scan")
    only = KeyFilter(["robot1/**"], ["robot1/camera/**"])
    assert only("robot1/scan") and not only("robot1/camera/color/image_raw/compressed") and not only("robot2/scan")


def test_recording_settings_have_bounds() -> None:
    assert load_config(None).recording.flush_interval_s == 1.0
    with pytest.raises(ConfigError, match="compression"):
        load_config(None, overrides=['recording.compression="lz4"'])
