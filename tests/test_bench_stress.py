"""The stress bench (bench/stress.py, bench/stress_scenarios.py, bench/decidable.py): what the generated
scenarios hold, that the fairness checks refuse what a careful watcher could not decide (and accept the
paper's scenarios), how a failure's cause is named, and a one-run smoke run of `heeler bench stress`."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from bench import decidable
from bench.evaluation import Contact, FrameRecord, RunRow
from bench.stress import failure_cause
from bench.stress_scenarios import generate, write
from robot_side.sim.scenario import PersonSpec, load_scenario, make_scenario
from tests.conftest import REPO


@pytest.fixture(scope="module")
def generated():
    return [generate(7, i) for i in range(4)]


def _differences(target: PersonSpec, other: PersonSpec) -> set[str]:
    out = set()
    if other.trousers != target.trousers:
        out.add("trousers")
    if other.hair != target.hair:
        out.add("hair")
    if other.height_cm != target.height_cm:
        out.add("height")
    return out


def test_each_scenario_has_one_to_four_lookalikes_each_told_apart_by_something(generated) -> None:
    for g in generated:
        sc = g.scenario
        target = sc.target
        looks = [p for p in sc.people if p.shirt == target.shirt and p is not target]
        assert 1 <= len(looks) <= 4, g.name
        assert len(looks) == g.features["lookalikes"]
        for p in looks:
            diff = _differences(target, p)
            assert diff, f"{g.name}: {p.name} is identical to the target"
            assert p.skin == target.skin and p.build_scale == target.build_scale
            dh = abs(p.height_cm - target.height_cm)
            if "height" in diff:
                assert 3 <= dh <= 8, (g.name, p.name, dh)
            if diff == {"height"} and dh > 5:
                assert any("height" in x and "only" not in x for x in g.features["placements"])
        others = [p for p in sc.people if p.shirt != target.shirt]
        assert all(p.role != "volunteer" for p in others)


def test_the_written_file_is_the_run_and_the_same_seed_draws_the_same_scenario(generated, tmp_path) -> None:
    g = generated[1]
    path = write(g, tmp_path)
    again = load_scenario(str(path))
    assert again.seed == g.scenario.seed == g.data["seed"]
    assert again.people == g.scenario.people  # no per-seed variation: the file is exactly what was checked
    assert load_scenario(str(path), seed=5).people == g.scenario.people  # another seed moves only the noise
    assert generate(7, 1).toml() == g.toml()
    assert generate(8, 1).toml() != g.toml()


def test_generated_scenarios_are_valid_and_fair_after_the_round_trip(generated, tmp_path) -> None:
    for g in generated:
        sc = load_scenario(str(write(g, tmp_path)))
        tracks = decidable.sample(sc)
        assert decidable.physical_problems(sc, tracks) == []
        assert decidable.decidability_problems(sc, tracks, decidable.seen_shares(sc, tracks)) == []


@pytest.mark.parametrize("name", ["corridor_blue", "corridor_white", "corridor_black", "target_hidden_2s",
                                  "side_by_side_same_direction", "side_by_side_opposite", "pass_between_two"])
def test_the_paper_scenarios_are_decidable(name) -> None:
    sc = load_scenario(name)
    tracks = decidable.sample(sc)
    assert decidable.decidability_problems(sc, tracks, decidable.seen_shares(sc, tracks)) == []


def _with(sc, *people: PersonSpec):
    spec = dataclasses.replace(sc.spec, people=sc.spec.people + tuple(people))
    return make_scenario(spec)


def test_a_lookalike_stepping_out_where_the_hidden_target_would_be_is_refused() -> None:
    base = load_scenario("target_hidden_2s")
    # H hides the target (A, blue) from 22.4 s to 25.4 s near x 14-16. L, in A's shirt, waits in room S1, steps
    # out of its door while A is hidden and walks on 0.7 m beside where A is by then (then stands further on).
    L = PersonSpec(name="L", role="volunteer", shirt="blue", trousers="black", hair="brown", height_cm=178,
                   speed=0.8, start_s=20.9, vary=False,
                   path=((15.1, 4.0), (15.1, 6.1), (16.0, 6.6), (24.0, 6.6)))
    sc = _with(base, L)
    tracks = decidable.sample(sc)
    problems = decidable.decidability_problems(sc, tracks, decidable.seen_shares(sc, tracks))
    assert any("look-alike L" in p for p in problems), problems
    # The same person in another shirt is no look-alike: nothing to confuse.
    other = _with(base, dataclasses.replace(L, shirt="green"))
    tracks = decidable.sample(other)
    assert decidable.decidability_problems(other, tracks, decidable.seen_shares(other, tracks)) == []


def test_walking_through_a_standing_person_or_a_wall_is_refused() -> None:
    base = load_scenario("short_follow")
    through = PersonSpec(name="P", role="passerby", shirt="green", speed=1.0, start_s=0.0, vary=False,
                         path=((18.0, 7.98), (9.0, 7.98)))  # straight through B standing at (11.5, 7.98)
    sc = _with(base, through)
    problems = decidable.physical_problems(sc, decidable.sample(sc))
    assert any(p.startswith(("P and B come", "B and P come")) for p in problems), problems
    grazing = dataclasses.replace(through, path=((18.0, 8.25), (16.5, 8.25)))
    sc = _with(base, grazing)
    assert any(p.startswith("P passes") and "from a wall" in p for p in decidable.physical_problems(sc, decidable.sample(sc)))


def _row(**kw) -> RunRow:
    base = dict(scenario="s", features=4, seed=1, success=False, reason="r", target_m=20.0, robot_m=18.0,
                robot_time_s=30.0, mean_speed=0.6, N=100, N_m=100, n=50, n_m=50, wrong=0, fps=500.0,
                camera_fps=30.0, final_distance_m=8.0, collisions=0)
    return RunRow(**{**base, **kw})


def _ev(named: list, at_end, *, selected: bool = True):
    """An evaluator's records naming ``named`` frame by frame, then ``at_end`` over the 4 s after the arrival."""
    recs = [FrameRecord(k, k / 30.0, "tracking", n, True, True, n == 0, (0.0, 0.0), (1.0, 0.0)) for k, n in enumerate(named)]
    return SimpleNamespace(records=recs, after_arrival=[at_end] * 120, camera_fps=30.0,
                           selected_truth=object() if selected else None)


def test_failure_causes_follow_their_definitions() -> None:
    look = {2, 3}
    # A look-alike named for 1.2 s in a row, then the target again: took a look-alike.
    assert failure_cause(_row(), _ev([0] * 30 + [2] * 36 + [0] * 30, 0), look, 0)[0] == "took a look-alike"
    # Briefly (0.5 s) is not taking them; the robot ended lost.
    assert failure_cause(_row(), _ev([0] * 30 + [2] * 15 + [None] * 30, None), look, 0)[0] == "lost and stopped"
    # Named at the end, however briefly.
    assert failure_cause(_row(), _ev([0] * 30, 3), look, 0)[0] == "took a look-alike"
    # Someone in another shirt for 2 s.
    assert failure_cause(_row(), _ev([0] * 30 + [5] * 60, 5), look, 0)[0] == "took someone else"
    # A collision while following the right person: driving into someone, or someone walking into it.
    ev = _ev([0] * 60, 0)
    ev.contacts = [Contact(12.5, "person:F", 0.61)]
    assert failure_cause(_row(collisions=1), ev, look, 0) == ("collision", "person:F at t = 12.5 s, the robot driving at 0.61 m/s")
    ev.contacts = [Contact(12.5, "person:F", 0.0)]
    assert failure_cause(_row(collisions=1), ev, look, 0)[1] == "person:F at t = 12.5 s, the robot standing: walked into"
    # The right person named at the end, the robot not there (it never moved in these 2 s).
    cause, detail = failure_cause(_row(), _ev([0] * 60, 0), look, 0)
    assert cause == "stuck" and "stood for 2.0 s, 1.0 m from it" in detail
    # Someone else selected at the start; never selected.
    assert failure_cause(_row(), _ev([4] * 10 + [0] * 50, 0), look, 0) == ("other", "person 4 selected at the start")
    assert failure_cause(_row(), _ev([], None, selected=False), look, 0)[0] == "other"
    assert failure_cause(_row(success=True), _ev([0] * 60, 0), look, 0) == ("", "")
    # Lost before the arrival and named only now and then after it: lost, however the last verdict went.
    ev = _ev([0] * 30 + [None] * 60, None)
    ev.after_arrival[50] = 0
    assert failure_cause(_row(), ev, look, 0)[0] == "lost and stopped"


def test_bench_stress_smoke_run_writes_runs_and_the_scenario_to_replay(tmp_path) -> None:
    out_json, folder = tmp_path / "stress.json", tmp_path / "scenarios"
    out = subprocess.run([sys.executable, "-m", "common.cli", "bench", "stress", "--n", "1", "--seed", "3", "--short",
                          "--jobs", "1", "--no-progress", "--json", str(out_json), "--save", str(folder)],
                         cwd=REPO, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    doc = json.loads(out_json.read_text())
    assert doc["complete"] and doc["n"] == 1
    (run,) = doc["runs"]
    path = Path(run["scenario_file"])
    assert path.parent == folder and path.is_file()
    sc = load_scenario(str(path))
    assert run["seed"] == sc.seed and run["scenario"] == sc.name
    assert run["N"] > 0 and run["n"] <= run["N"]
    assert (run["cause"] == "") == run["success"]
    assert doc["summary"]["runs"] == 1 and set(doc["summary"]["causes"]) >= {"took a look-alike", "stuck"}
    assert "failures by cause" in out.stdout


def test_the_evaluator_notes_each_contact_and_whether_the_robot_was_driving() -> None:
    from common.config.sim import OracleSection
    from bench.evaluation import RunEvaluator

    ev = RunEvaluator(OracleSection())

    def truth(k: int, travelled: float, collisions: int, what: str = ""):
        t = k / 30.0
        return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=int(t), nanosec=round((t % 1) * 1e9))),
                               sim_time_s=t, robot_travelled_m=travelled, collisions=collisions, last_collision=what)

    for k in range(30):        # driving at 0.6 m/s, touching a wall at frame 20
        ev.on_truth(truth(k, 0.02 * k, int(k >= 20), "wall"))
    for k in range(30, 60):    # standing, and someone walks into it at frame 50
        ev.on_truth(truth(k, 0.58, 1 + int(k >= 50), "person:F" if k >= 50 else "wall"))
    assert [(c.what, round(c.time_s, 2)) for c in ev.contacts] == [("wall", 0.67), ("person:F", 1.67)]
    assert ev.contacts[0].robot_speed == pytest.approx(0.6, abs=0.01)
    assert ev.contacts[1].robot_speed == pytest.approx(0.0, abs=1e-9)
