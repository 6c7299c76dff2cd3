"""Secure by default off the loopback: plain listening where other hosts reach it is refused (exit 2, says
how to set up TLS) unless ``zenoh.allow_insecure``, which then warns in every status; the two-machine configs
ship TLS and access control, and the README's recipe from `heeler certs` to a driving workstation works."""

from __future__ import annotations

import threading

import pytest

from common import keys
from common.config import load_config
from common.config.transport import EndpointsSection
from common.transport import Wire, insecure_listen
from tests.conftest import REPO, free_port, heeler, wait_until
from tests.network_util import Probe, stop_all


@pytest.mark.parametrize("endpoint, insecure", [
    ("tcp/127.0.0.1:7447", False), ("tcp/[::1]:7447", False), ("tcp/localhost:7447", False),
    ("tcp/127.0.0.1:7447#iface=lo", False), ("unixsock-stream//tmp/z.sock", False),
    ("tls/0.0.0.0:7447", False), ("quic/192.168.1.10:7447", False),
    ("tcp/0.0.0.0:7447", True), ("tcp/[::]:7447", True), ("tcp/192.168.1.10:7447", True),
    ("udp/0.0.0.0:7447", True), ("tcp/robot1.local:7447", True), ("ws/10.0.0.2:8080", True),
])
def test_which_listen_endpoints_other_hosts_reach_without_tls(endpoint, insecure):
    assert insecure_listen(EndpointsSection(mode="router", listen=(endpoint,))) == ([endpoint] if insecure else [])


def test_listening_on_the_network_without_tls_is_refused_with_how_to_set_it_up():
    proc = heeler("robot", "--set", f'zenoh.robot.listen=["tcp/0.0.0.0:{free_port()}"]')
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    line = err.strip().splitlines()[-1]
    assert line.startswith("heeler robot: error: config: zenoh.robot.listen = ") and "without TLS" in line, err
    assert "heeler certs" in line and "zenoh.allow_insecure = true" in line and "Traceback" not in err


def test_the_router_defaults_to_loopback_and_is_refused_on_the_network_without_tls():
    assert load_config(None).zenoh.router.listen == ("tcp/127.0.0.1:7447",)
    proc = heeler("router", "--set", f'zenoh.router.listen=["tcp/0.0.0.0:{free_port()}"]')
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and "zenoh.router.listen" in err and "heeler certs" in err, err


def test_allow_insecure_runs_and_every_status_of_the_process_warns():
    port = free_port()
    robot = heeler("robot", "--set", f'zenoh.robot.listen=["tcp/0.0.0.0:{port}"]', "--set", "zenoh.allow_insecure=true",
                   "--set", "status.period_s=0.2")
    wire = None
    try:
        cfg = load_config(None, overrides=[f'zenoh.workstation.connect=["tcp/127.0.0.1:{port}"]'])
        wire = Wire.open(cfg, "probe")
        arrays: list[list[str]] = []
        lock = threading.Lock()

        def on_status(msg, info) -> None:
            with lock:
                arrays.append([f"{st.name}|{st.level}|{st.message}" for st in msg.status])

        wire.subscribe(keys.STATUS, on_status)
        assert wait_until(lambda: len(arrays) >= 10, 30), "no status from the robot"
    finally:
        if wire is not None:
            wire.close()
        stop_all(robot)
    with lock:
        seen = list(arrays)
    warned = [a for a in seen if any(s.startswith("robot/security|1|listening without TLS on tcp/0.0.0.0:") and
                                     "any host on the network can drive the robot" in s for s in a)]
    assert len(warned) == len(seen), [a for a in seen if a not in warned][:2]


def test_the_two_machine_configs_listen_and_connect_over_mutual_tls_with_access_control():
    robot, ws = load_config(REPO / "configs" / "robot.toml"), load_config(REPO / "configs" / "workstation.toml")
    assert robot.zenoh.robot.listen and all(e.startswith("tls/") for e in robot.zenoh.robot.listen)
    assert robot.access_control.enabled and robot.access_control.robots[0].drivers == ("workstation",)
    assert robot.zenoh.tls.certificate.name == "robot1.pem" and robot.zenoh.tls.mutual
    assert ws.zenoh.workstation.mode == "client" and all(e.startswith("tls/") for e in ws.zenoh.workstation.connect)
    assert ws.zenoh.tls.certificate.name == "workstation.pem"
    assert robot.zenoh.tls.root_ca == ws.zenoh.tls.root_ca  # one CA, from `heeler certs`
    for name in ("robot.toml", "workstation.toml", "local.toml", "two-robots-router.toml", "perception-on-robot.toml"):
        cfg = load_config(REPO / "configs" / name)
        for role in (cfg.zenoh.robot, cfg.zenoh.router):
            assert not insecure_listen(role), (name, role.listen)


def test_the_readme_recipe_from_heeler_certs_to_a_driving_workstation(tmp_path):
    """README "Two machines, with TLS", on one host: certificates, the shipped robot and workstation configs
    (only the address, the certificates' folder and the hardware changed), and `heeler drive` moves the robot."""
    certs = tmp_path / "certs"
    made = heeler("certs", "--out", str(certs), "--san", "localhost", "robot1", "workstation")
    out, err = made.communicate(timeout=60)
    assert made.returncode == 0, err
    port = free_port()

    def tls(name: str) -> list[str]:
        return ["--set", f'zenoh.tls.root_ca="{certs / "ca.pem"}"', "--set", f'zenoh.tls.certificate="{certs / f"{name}.pem"}"',
                "--set", f'zenoh.tls.private_key="{certs / f"{name}.key"}"']

    no_hardware = ["--set", 'base.kind="kinematic"', "--set", 'lidar.kind="none"', "--set", "camera.fps=5",
                   "--set", f'safety.joystick="{tmp_path / "no-joystick"}"']
    robot = heeler("robot", "--config", "configs/robot.toml", "--set", f'zenoh.robot.listen=["tls/localhost:{port}"]',
                   *tls("robot1"), *no_hardware)
    ws_sets = ["--set", f'zenoh.workstation.connect=["tls/localhost:{port}"]', *tls("workstation")]
    probe = None
    try:
        ws_cfg = load_config(REPO / "configs" / "workstation.toml", overrides=[a for a in ws_sets if a != "--set"])
        probe = Probe(ws_cfg)
        assert wait_until(lambda: probe.latest_odom() is not None, 30), "the robot did not come up over TLS"
        start_x = probe.latest_odom()[1]
        drive = heeler("drive", "0.3", "0", "--for", "1", "--config", "configs/workstation.toml", *ws_sets)
        _o, err = drive.communicate(timeout=60)
        assert drive.returncode == 0, err
        assert wait_until(lambda: probe.latest_odom()[1] - start_x > 0.15, 10), "the workstation did not drive it"
        assert probe.value("robot/access", "peer:workstation") == "driver"
        assert probe.value("robot/security", "insecure_listen") is None  # nothing to warn about
    finally:
        if probe is not None:
            probe.close()
        stop_all(robot)
