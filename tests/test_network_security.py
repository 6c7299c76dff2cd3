"""Mutual TLS and Zenoh access control on loopback, against a real robot process.

The robot listens on tls/ with its own certificate and grants: ``workstation`` drives,
``viewer`` watches, ``stranger`` has a certificate from the same CA and no grant.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest
import zenoh

from common import keys
from common import messages as m
from common.certs import issue_set
from common.config import load_config
from common.transport import Wire, endpoints_of, zenoh_config
from tests.conftest import free_port, heeler, wait_until
from tests.network_util import OutputDrain, Probe, make_pki, stop_all, tls_toml

ACL_TRACE = "zenoh::net::routing::interceptor::access_control=trace"


def _client_toml(pki: Path, identity: str, port: int, *, scheme: str = "tls") -> str:
    return (f'[zenoh.workstation]\nconnect = ["{scheme}/localhost:{port}"]\n' + tls_toml(pki, identity))


@pytest.fixture(scope="module")
def secured(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tls")
    pki = make_pki(tmp / "pki", ["robot1", "workstation", "viewer", "stranger"])
    issue_set(tmp / "rogue", ["workstation"])  # same name, another CA
    port = free_port()
    robot_toml = tmp / "robot.toml"
    robot_toml.write_text(f'[zenoh.robot]\nlisten = ["tls/localhost:{port}"]\n' + tls_toml(pki, "robot1") + """
[camera]
fps = 5.0

[access_control]
enabled = true

[[access_control.robots]]
namespace = "robot1"
drivers = ["workstation"]
viewers = ["viewer"]
""")
    configs = {}
    for name in ("workstation", "viewer", "stranger"):
        path = tmp / f"{name}.toml"
        path.write_text(_client_toml(pki, name, port))
        configs[name] = load_config(path)
    robot = heeler("robot", "--config", str(robot_toml), env={**os.environ, "RUST_LOG": ACL_TRACE})
    log = OutputDrain(robot)
    viewer = Probe(configs["viewer"], role="viewer")
    try:
        assert wait_until(lambda: viewer.latest_odom() is not None, 20), "".join(log.lines[-20:])
        yield dict(tmp=tmp, pki=pki, port=port, configs=configs, robot=robot, log=log, viewer=viewer)
    finally:
        viewer.close()
        stop_all(robot)


def _try_open(text: str, tmp: Path, name: str, *, timeout_ms: int = 1000) -> zenoh.Session | None:
    path = tmp / f"{name}.toml"
    path.write_text(text)
    cfg = load_config(path)
    conf = zenoh_config(cfg.zenoh, endpoints_of(cfg, "workstation"))
    conf.insert_json5("connect/timeout_ms", json.dumps(timeout_ms))
    try:
        return zenoh.open(conf)
    except zenoh.ZError:
        return None


def _frames_seen(wire: Wire, seconds: float) -> int:
    seen: list[int] = []
    sub = wire.subscribe(keys.COLOR, lambda msg, info: seen.append(1))
    time.sleep(seconds)
    sub.close()
    return len(seen)


def _publish_for(wire: Wire, topic, msg, seconds: float, rate_hz: float = 20.0) -> int:
    sent, start = 0, time.monotonic()
    while time.monotonic() - start < seconds:
        wire.publish(topic, msg)
        sent += 1
        time.sleep(1.0 / rate_hz)
    return sent


def test_peers_without_a_valid_certificate_cannot_connect(secured) -> None:
    tmp, port = secured["tmp"], secured["port"]
    rogue = tls_toml(tmp / "rogue", "workstation").replace(str(tmp / "rogue" / "ca.pem"), str(secured["pki"] / "ca.pem"))
    assert _try_open(f'[zenoh.workstation]\nconnect = ["tls/localhost:{port}"]\n' + rogue, tmp, "rogue") is None
    no_cert = f'[zenoh.workstation]\nconnect = ["tls/localhost:{port}"]\n[zenoh.tls]\nroot_ca = "{secured["pki"] / "ca.pem"}"\nmutual = false\n'
    assert _try_open(no_cert, tmp, "nocert") is None
    assert _try_open(f'[zenoh.workstation]\nconnect = ["tcp/localhost:{port}"]\n', tmp, "plain") is None
    # The same client with the CA's own certificate gets in (the refusals were about the certificate).
    good = _try_open(_client_toml(secured["pki"], "stranger", port), tmp, "good")
    assert good is not None
    good.close()
    assert secured["robot"].poll() is None


def test_the_workstation_drives_and_receives_the_camera(secured) -> None:
    viewer = secured["viewer"]
    ws = Wire.open(secured["configs"]["workstation"], "workstation")
    try:
        ws.announce("workstation")
        assert _frames_seen(ws, 1.0) >= 2
        start_x = viewer.latest_odom()[1]
        _publish_for(ws, keys.CMD_VEL, m.twist(0.3, 0.0), 1.0)
        assert wait_until(lambda: viewer.latest_odom()[2] >= 0.29, 3)
        for _ in range(3):
            ws.publish(keys.CMD_VEL, m.twist(0.0, 0.0))
        assert wait_until(lambda: viewer.latest_odom()[2] == 0.0, 3)
        assert viewer.latest_odom()[1] - start_x > 0.15
        assert wait_until(lambda: viewer.value("robot/access", "peer:workstation") == "driver", 3)
    finally:
        ws.close()


def test_a_viewer_watches_but_its_commands_are_rejected_at_the_robot(secured) -> None:
    viewer, log = secured["viewer"], secured["log"]
    zid = str(viewer.wire.session.info.zid())
    assert _frames_seen(viewer.wire, 1.0) >= 2  # only known identities see the camera: the viewer is one
    assert wait_until(lambda: viewer.value("robot/wire", "cmd_vel_received") is not None, 3)
    received_before = int(viewer.value("robot/wire", "cmd_vel_received"))
    start = time.monotonic()
    sent = _publish_for(viewer.wire, keys.CMD_VEL, m.twist(0.5, 0.0), 1.0)
    viewer.wire.publish(keys.ESTOP, m.boolean(False))
    viewer.wire.publish(keys.SELECT, m.msg_class(m.SELECT_TARGET)(header=m.header(0), mode=2, u=0, v=0, track_id=0))
    viewer.wire.publish(keys.RESUME, m.resume(0, m.RESUME_MANUAL, 99))
    time.sleep(0.5)
    assert all(vx == 0.0 for _t, _x, vx in viewer.odom_since(start))  # never reached the base
    assert wait_until(lambda: time.monotonic() - start > 1.6 and
                      int(viewer.value("robot/wire", "cmd_vel_received")) == received_before, 3)
    # Zenoh's access control at the robot refused each of them, naming the viewer.
    refused = {t.name: len(log.matching(zid, f"unauthorized to Put (ingress) on robot1/{t.name}"))
               for t in (keys.CMD_VEL, keys.ESTOP, keys.SELECT, keys.RESUME)}
    assert refused[keys.CMD_VEL.name] >= sent and min(refused.values()) >= 1, refused
    assert log.matching(zid, "CertCommonName(viewer)")
    assert viewer.value("robot/access", "peer:viewer") == "viewer"
    # ... and the robot's status counts every refused message, per identity and key (the log also has the lines
    # that fill a key's decision cache, which are not messages). Nobody here subscribes target/select, so the
    # viewer's Zenoh may not send it at all (it does when it has not yet learnt that): 0 or 1 to refuse.
    def counted() -> dict[str, int]:
        return {name: int(viewer.value("robot/acl", f"refused:viewer:robot1/{name}", "0")) for name in refused}

    assert wait_until(lambda: counted()[keys.CMD_VEL.name] >= sent, 5), counted()
    got = counted()
    assert {k: v for k, v in got.items() if k != keys.SELECT.name} == \
        {keys.CMD_VEL.name: sent, keys.ESTOP.name: 1, keys.RESUME.name: 1} and got[keys.SELECT.name] <= 1, got
    assert "publication(s) refused by access control: viewer → robot1/cmd_vel" in viewer.message("robot/acl")
    print(f"viewer: {sent} cmd_vel sent, {refused} refusal lines at the robot, {counted()} in its status, "
          "0 reached the base")


def test_an_identity_without_a_grant_connects_and_gets_nothing(secured) -> None:
    viewer = secured["viewer"]
    stranger = Wire.open(secured["configs"]["stranger"], "workstation")
    try:
        assert wait_until(lambda: viewer.value("robot/access", "peer:stranger") == "none", 5)
        assert "ungranted peer(s) connected: stranger" in viewer.message("robot/access")
        assert _frames_seen(stranger, 1.0) == 0
        start = time.monotonic()
        _publish_for(stranger, keys.CMD_VEL, m.twist(0.5, 0.0), 0.5)
        time.sleep(0.3)
        assert all(vx == 0.0 for _t, _x, vx in viewer.odom_since(start))
        zid = str(stranger.session.info.zid())
        assert secured["log"].matching(zid, "did not match any configured ACL subject")
    finally:
        stranger.close()



# -- counting refusals from Zenoh's own trace (Zenoh 1.10 has no hook for them) ----------------------------

ZID = "fd9f998b8171629ca7df7d21820a3174"
SUBJECT = f"Interface(lo)+CertCommonName(viewer)+Transport(Tls)+{ZID}"


def _line(thread: int, text: str) -> str:  # as tracing-subscriber prints it (colours stripped)
    return f"2026-12-16T22:55:03.479034Z TRACE rx-0 ThreadId({thread}) {ACL_TRACE.split('=')[0]}: {text}\n"


def test_the_trace_reader_counts_refused_messages_not_the_lines_that_fill_a_decision_cache():
    from common.acl_refusals import AclTrace

    trace = AclTrace()
    lines = [
        _line(14, "ACL (ingress): caching permissions for `robot1/cmd_vel` ..."),
        _line(14, f"{ZID} on {SUBJECT} is unauthorized to Query (ingress) on robot1/cmd_vel"),
        _line(14, f"{ZID} on {SUBJECT} is unauthorized to Put (ingress) on robot1/cmd_vel"),  # a decision, cached
        _line(14, f"{ZID} on {SUBJECT} is unauthorized to Delete (ingress) on robot1/cmd_vel"),
        _line(14, f"Using cached result: {ZID} is unauthorized to Put (ingress) on robot1/cmd_vel"),  # message 1
        _line(15, f"Using cached result: {ZID} is unauthorized to Put (ingress) on robot1/cmd_vel"),  # message 2
        _line(15, f"Using cached result: {ZID} is authorized to Put (ingress) on robot1/odom"),
        _line(16, f"Using cached result: {ZID} is unauthorized to Put (egress) on robot1/status"),  # not a publish
        _line(14, f"{ZID} on {SUBJECT} is unauthorized to Put (ingress) on robot1/estop"),  # no cache: message 3
        _line(14, "Using cached result: 0a0b is unauthorized to Put (ingress) on robot1/estop"),  # unnamed peer
    ]
    assert [trace.feed(ln) for ln in lines] == [None, None, None, None, ("viewer", "robot1/cmd_vel"),
                                                ("viewer", "robot1/cmd_vel"), None, None, ("viewer", "robot1/estop"),
                                                ("0a0b", "robot1/estop")]


def test_without_rust_log_the_refusals_are_counted_and_the_trace_stays_off_stdout(tmp_path):
    """The robot's own stdout (fd 1) is read for the trace; Python's prints still reach the real stdout."""
    import subprocess
    import sys

    from tests.conftest import REPO

    pki = make_pki(tmp_path / "pki", ["robot1", "viewer"])
    port = free_port()
    script = f'''
import time
from common.acl_refusals import AclRefusals
refusals = AclRefusals().install()
from common.config import load_config
from common.transport import Wire
tls = lambda n: ['zenoh.tls.root_ca="{pki}/ca.pem"', f'zenoh.tls.certificate="{pki}/{{n}}.pem"',
                 f'zenoh.tls.private_key="{pki}/{{n}}.key"']
robot = Wire.open(load_config(None, overrides=['zenoh.robot.listen=["tls/localhost:{port}"]', *tls("robot1"),
    "access_control.enabled=true", 'access_control.robots=[{{namespace="robot1", viewers=["viewer"]}}]']), "robot")
got = []
robot.session.declare_subscriber("robot1/cmd_vel", lambda s: got.append(s))
viewer = Wire.open(load_config(None, overrides=['zenoh.workstation.connect=["tls/localhost:{port}"]',
                                                *tls("viewer")]), "viewer")
time.sleep(0.5)
pub = viewer.session.declare_publisher("robot1/cmd_vel")
for _ in range(15):
    pub.put(b"x")
    viewer.session.put("robot1/estop", b"y")  # no declared publisher: not cached
    time.sleep(0.02)
deadline = time.monotonic() + 10
while sum(refusals.snapshot().values()) < 30 and time.monotonic() < deadline:
    time.sleep(0.05)
print("delivered", len(got), "refused", sorted(refusals.snapshot().items()), flush=True)
viewer.close(); robot.close()
'''
    env = {k: v for k, v in os.environ.items() if k != "RUST_LOG"}
    run = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=60, env=env)
    assert run.returncode == 0, run.stderr
    assert "delivered 0 refused [(('viewer', 'robot1/cmd_vel'), 15), (('viewer', 'robot1/estop'), 15)]" in run.stdout, \
        run.stdout[-2000:]
    assert "unauthorized" not in run.stdout and "TRACE" not in run.stdout, run.stdout[-2000:]
