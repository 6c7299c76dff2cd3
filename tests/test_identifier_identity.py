"""The identity mode (DESIGN §3b) on synthetic RGB-D sequences: continuity, reachability, companions, the
appearance margin, time windows at any frame rate, and a track handed to someone in another shirt.

People are box figures (bench/synthetic_people.py) standing at (x right, z forward) metres; the robot does
not move, so the floor frame is the camera's. Each test says what fails without the mechanism it checks.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from bench.synthetic_people import RED, Person, Scene
from common.camera import CameraModel
from common.config import load_config
from workstation_side.identifier import Observation, TargetIdentifier
from workstation_side.identifier.identity.reach import reachable, seen
from workstation_side.identifier.identity.rules import IdentityRules
from workstation_side.identifier.memory import Whereabouts

CFG = load_config(None, overrides=['identifier.mode="identity"'])
CAMERA = CameraModel.from_config(CFG.camera)
TARGET, TWIN, OTHER = 1, 2, 3
FPS = 30.0


def run(scene: Scene, frames: int, step, *, cfg=CFG.identifier, fps: float = FPS, seed: int = 1):
    """Select person 0 in frame 0, then ``step(t, people)`` before each frame; per frame (verdict, who) where
    ``who`` is the track id person 0 (the target) has in that frame, or None when it is not detected."""
    rng = np.random.default_rng(seed)
    ident = TargetIdentifier(cfg, CAMERA)

    def observe(t: int):
        color, depth, ids, boxes, who = scene.render(rng)
        return Observation(color, depth, ids, boxes, stamp_ns=int(1e9 * (10.0 + t / fps))), who

    obs, _ = observe(0)
    ident.select(obs, track_id=scene.people[0].track_id)
    out = []
    for t in range(1, frames):
        step(t, scene.people)
        obs, who = observe(t)
        v = ident.update(obs)
        out.append((t, v, scene.people[0].track_id if 0 in who else None))
    return ident, out


def named(records, t0: int = 0, t1: int = 10**9) -> set:
    return {v.target_track_id for t, v, _ in records if t0 <= t < t1} - {None}


def wrong(records) -> list[int]:
    return [t for t, v, truth in records if v.target_track_id is not None and v.target_track_id != truth]


def test_a_look_alike_out_of_reach_is_not_taken_while_the_target_is_hidden():
    """The target vanishes (an occluder, a door) at 3 m; 0.2 s later its identical twin, never seen beside
    it, comes into view 5 m further on. Nobody could walk that far that fast: the twin is not the target,
    however alike. The target comes back near where it vanished, 1 s later: it is."""
    scene = Scene(CAMERA, [Person(TARGET, 0.0, 3.0, 1.75), Person(TWIN, 1.0, 8.0, 1.75, visible=False)])

    def step(t: int, people: list[Person]) -> None:
        people[0].visible = not 30 <= t < 60
        people[1].visible = t >= 36
        if t == 60:
            people[0].track_id, people[0].x = 7, 0.4  # back under a new id, a step further

    _ident, records = run(scene, 90, step)
    assert named(records, 30, 60) == set(), "nobody while the target is hidden and the twin out of its reach"
    assert wrong(records) == []
    assert named(records, 75) == {7}
    # Without the walking limits the twin is taken for the target.
    loose = replace(CFG.identifier, identity=replace(CFG.identifier.identity, walk_speed_max=100.0,
                                                      walk_accel_max=1000.0, velocity_change_max=100.0))
    scene.people[:] = [Person(TARGET, 0.0, 3.0, 1.75), Person(TWIN, 1.0, 8.0, 1.75, visible=False)]
    _ident, records = run(scene, 60, step, cfg=loose)
    assert TWIN in named(records, 30, 60)


def test_someone_seen_beside_the_target_is_never_taken_for_it(monkeypatch):
    """A twin — the same looks, to the pixel — comes up beside the target (a companion); the target vanishes,
    the twin stays, where the target could be. The twin was tracked as someone else while the target was in
    view: never the target, though looks cannot tell. The target comes back under a new id: looking as much
    like the target as the target itself did (the model, followed for 4 s, is no surer of either), and the twin
    accounted for, it is the target."""
    COMES, HIDES, BACK = 110, 125, 165

    def people() -> list[Person]:
        return [Person(TARGET, -0.4, 3.0, 1.75), Person(TWIN, 0.4, 3.0, 1.75, visible=False)]

    def step(t: int, people: list[Person]) -> None:
        people[1].visible = t >= COMES
        people[0].visible = not HIDES <= t < BACK
        if t == BACK:
            people[0].track_id = 7

    scene = Scene(CAMERA, people())
    ident, records = run(scene, BACK + 30, step)
    assert TWIN in ident.memory.companions
    assert named(records, HIDES, BACK) == set() and wrong(records) == []
    assert named(records, BACK + 15) == {7}
    # Without companions (nobody proven someone else) the twin is taken for the target once it is hidden.
    monkeypatch.setattr(IdentityRules, "others", lambda self, frame, i: (np.zeros(frame.n, dtype=bool),) * 2)
    _ident, records = run(Scene(CAMERA, people()), BACK, step)
    assert TWIN in named(records, HIDES, BACK)


def test_two_alike_candidates_leave_nobody_named():
    """The target vanishes; two people who look just like it appear where it could be, neither seen beside
    it. Which one it is cannot be told: nobody is named (the robot searches), rather than a guess."""
    scene = Scene(CAMERA, [Person(TARGET, 0.0, 3.0, 1.75), Person(TWIN, -0.5, 3.2, 1.75, visible=False),
                           Person(OTHER, 0.5, 3.2, 1.75, visible=False)])

    def step(t: int, people: list[Person]) -> None:
        people[0].visible = t < 30
        people[1].visible = people[2].visible = t >= 35

    _ident, records = run(scene, 80, step)
    assert named(records, 30) == set()
    assert records[-1][1].state == "lost"


@pytest.mark.parametrize("fps", [10.0, 30.0])
def test_evidence_is_gathered_over_time_not_frames(fps: float):
    """A target back under a new id after 1 s hidden is named once its looks have been seen for ``window_s``:
    the same time at 10 fps as at 30."""
    scene = Scene(CAMERA, [Person(TARGET, 0.0, 3.0, 1.75)])
    back = int(2 * fps)

    def step(t: int, people: list[Person]) -> None:
        people[0].visible = not int(fps) <= t < back
        if t == back:
            people[0].track_id = 7

    _ident, records = run(scene, int(4 * fps), step, fps=fps)
    first = min(t for t, v, _ in records if v.target_track_id == 7)
    delay_s = (first - back) / fps
    window = CFG.identifier.identity.window_s
    assert window - 1.0 / fps <= delay_s <= window + 1.5 / fps


def test_its_track_handed_to_someone_in_another_shirt_is_given_up_for_the_target():
    """The tracker gives the target's track to a red-shirted person stepping into its place, and the target,
    beside, a new track: place and height say the red one. Its looks refute it within a window; the target is
    named again under its new id (not refused as seen beside it: it did not look like the target then)."""
    scene = Scene(CAMERA, [Person(TARGET, -0.3, 3.0, 1.75), Person(5, 1.4, 3.0, 1.74, shirt=RED)])
    NEW, AT = 9, 4 * int(FPS)  # followed clearly for 4 s: the model knows what the target usually looks like

    def swap(t: int, people: list[Person]) -> None:
        if t == AT:
            people[0].track_id, people[0].x = NEW, 0.9
            people[1].track_id, people[1].x = TARGET, -0.3

    ident, records = run(scene, AT + 60, swap)
    followed_red = wrong(records)
    window_frames = CFG.identifier.identity.window_s * FPS
    # The windowed score (the mean over window_s) is the red one's alone after a window, below the bar soon after.
    assert followed_red and followed_red[0] == AT and max(followed_red) <= AT + 2 * window_frames
    assert NEW not in ident.memory.companions
    later = [v.target_track_id for t, v, _ in records if t >= AT + 3 * window_frames]
    assert later == [NEW] * len(later)


def test_a_companion_swapped_with_the_target_by_the_tracker_is_taken_back(monkeypatch):
    """A look-alike in other trousers walks beside the target (a companion, learnt as someone else); the tracker
    swaps their ids. Continuity follows the look-alike until its trousers refute it; the refutation frees the
    people the target met a moment ago (one of them may carry its track now), and the target is named again."""
    SWAP = 4 * int(FPS)

    def people() -> list[Person]:
        return [Person(TARGET, -0.35, 3.0, 1.75), Person(TWIN, 0.35, 3.0, 1.75, trousers=(20, 20, 20))]

    def swap(t: int, people: list[Person]) -> None:
        if t == SWAP:
            people[0].track_id, people[1].track_id = TWIN, TARGET

    ident, records = run(Scene(CAMERA, people()), SWAP + 60, swap)
    followed_twin = wrong(records)
    assert followed_twin and followed_twin[0] == SWAP and max(followed_twin) <= SWAP + 2 * CFG.identifier.identity.window_s * FPS
    assert records[-1][1].target_track_id == TWIN
    # Without freeing the companions met, the target, now under a companion's id, is never named again.
    monkeypatch.setattr(IdentityRules, "refute", IdentityRules.disown)
    _ident, records = run(Scene(CAMERA, people()), SWAP + 60, swap)
    assert TWIN not in named(records, SWAP)


def test_a_hidden_target_is_reported_moving_on_where_it_was_walking():
    """While hidden, the Verdict says where the target is on the floor: its last sighting moved on by its
    walking velocity (for a short while), so a controller can keep going its way."""
    scene = Scene(CAMERA, [Person(TARGET, 0.0, 3.0, 1.75)])

    def walk(t: int, people: list[Person]) -> None:
        people[0].z = 3.0 + 0.8 * t / FPS  # walking away at 0.8 m/s
        people[0].visible = t < 45

    _ident, records = run(scene, 60, walk)
    seen_at = records[43][1].target_floor_xy
    hidden = records[55][1]
    assert hidden.state == "lost" and hidden.seconds_lost == pytest.approx(12 / FPS, abs=0.02)
    ahead = hidden.target_floor_xy - seen_at
    assert ahead[0] == pytest.approx(0.8 * 12 / FPS, abs=0.1) and abs(ahead[1]) < 0.1


def test_reachable_region_grows_with_time_and_follows_the_walk():
    """Reachability alone: walking limits plus measurement noise; the velocity's course; unknown means possible."""
    cfg = CFG.identifier.identity
    where = Whereabouts()
    for k in range(10):  # walking along x at 1 m/s
        seen(where, 0.1 * k, np.array([0.1 * k, 0.0]), np.eye(2) * 0.01, None, cfg)
    assert where.velocity == pytest.approx([1.0, 0.0], abs=1e-6)
    cov = np.eye(2)[None] * 0.01
    at = lambda t, x, y: bool(reachable(where, 0.9 + t, np.array([[x, y]]), cov, cfg)[0])  # noqa: E731
    assert at(1.0, 1.9, 0.0)                          # walked on
    assert at(1.0, 0.9, 0.0)                          # stopped
    assert not at(0.2, 3.0, 0.0)                      # 2 m in 0.2 s
    assert not at(1.0, 0.9, 2.5) and at(3.0, 0.9, 2.5)  # off its course: only later
    assert not at(1.0, -1.6, 0.0)                     # 2.5 m back against its walk in 1 s
    assert bool(reachable(where, 1.0, np.array([[np.nan, np.nan]]), cov, cfg)[0])  # unknown: not ruled out


def test_more_alike_never_scores_less_the_target():
    """The identity mode's stumps are increasing: the target's own view half hidden (legs matching 0.5) beside a
    neighbour whose legs match 0.9 must not teach 'legs 0.9 → someone else' (TUD person 8 was refuted so, with
    matches [1, 1, 0.8]). Without ``increasing`` the model does learn it."""
    from workstation_side.identifier.boosting import OzaBoost

    rng = np.random.default_rng(0)
    # torso: the same shirt, hardly told apart; legs: the neighbour's match the target's learnt trousers better
    target = np.column_stack([rng.uniform(0.6, 1.0, 200), rng.uniform(0.4, 0.6, 200)])
    neighbour = np.column_stack([rng.uniform(0.4, 0.8, 200), rng.uniform(0.85, 0.95, 200)])
    X = np.empty((400, 2))
    X[0::2], X[1::2] = target, neighbour
    Y = np.tile([1, 0], 200)
    probe = np.column_stack([np.full(11, 0.9), np.linspace(0.0, 1.0, 11)])  # the target's torso, legs rising
    for increasing, monotone in ((True, True), (False, False)):
        model = OzaBoost(2, 2, n_models=20, seed=1, increasing=increasing)
        model.learn_stream(X, Y)
        p = model.predict_proba_many(probe)[:, 1]
        assert bool(np.all(np.diff(p) >= -1e-12)) == monotone, (increasing, np.round(p, 3))


def test_the_target_back_in_other_light_is_named_when_nothing_refutes_it(monkeypatch):
    """The target, followed 4 s, is hidden 1 s and comes back under a new id in dimmer light (its clothes at 85 %
    brightness: the model scores it 0.3–0.45, not the 0.7 it gave in the old light). Reachable, alone, and its
    looks not refuting it (above reject_score): it is named. With an absolute bar of accept_score (0.5) the
    robot would stand alone with it, naming nobody."""
    HIDES, BACK = 120, 150

    def step(t: int, people: list[Person]) -> None:
        people[0].visible = not HIDES <= t < BACK
        if t == BACK:
            p = people[0]
            p.track_id, p.shirt, p.trousers = 7, tuple(int(c * 0.85) for c in p.shirt), \
                tuple(int(c * 0.85) for c in p.trousers)

    _ident, records = run(Scene(CAMERA, [Person(TARGET, 0.0, 3.0, 1.75)]), BACK + 40, step)
    back = [v for t, v, _ in records if t >= BACK + 20]
    assert all(0.2 < v.scores[0] < 0.5 for v in back), [round(float(v.scores[0]), 2) for v in back]
    assert named(records, BACK + 20) == {7} and wrong(records) == []
    monkeypatch.setattr(IdentityRules, "acceptable", lambda self, memory, now_s: self.icfg.accept_score)
    _ident, records = run(Scene(CAMERA, [Person(TARGET, 0.0, 3.0, 1.75)]), BACK + 40, step)
    assert named(records, BACK) == set()


def test_a_candidate_less_like_the_target_than_someone_known_to_be_someone_else_is_not_named():
    """A twin walks beside the target (a companion: someone else, however alike). The target is hidden; a look-alike
    4 cm shorter steps out where it could be, the twin still in view. The model rates the newcomer below the twin,
    whom it knows is not the target: its looks do not single the newcomer out, and nobody is named (the robot
    searches). Without that comparison the newcomer, the only candidate and above the refuting bar, is taken
    (TUD-Stadtmitte: people seen beside the target in the same dark jackets, one of them taken the moment the
    target's track ended)."""
    HIDES, STEPS, END = 4 * int(FPS), 4 * int(FPS) + 5, 4 * int(FPS) + 60

    def people() -> list[Person]:
        return [Person(TARGET, -0.4, 3.0, 1.75), Person(TWIN, 0.4, 3.0, 1.75),
                Person(OTHER, -0.3, 3.1, 1.71, visible=False)]

    def step(t: int, people: list[Person]) -> None:
        people[0].visible = t < HIDES
        people[2].visible = t >= STEPS

    ident, records = run(Scene(CAMERA, people()), END, step)
    assert TWIN in ident.memory.companions and OTHER not in ident.memory.companions
    assert named(records, HIDES) == set()
    # Compared only with the other candidates (there are none), the newcomer is named.
    original = IdentityRules.find

    def without_known_others(self, frame, memory):
        visible = frame.visible.copy()
        frame.visible[np.isin(frame.obs.track_ids, list(memory.companions))] = False
        try:
            return original(self, frame, memory)
        finally:
            frame.visible[:] = visible

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(IdentityRules, "find", without_known_others)
        _ident, records = run(Scene(CAMERA, people()), END, step)
    assert OTHER in named(records, HIDES)


def test_the_targets_track_back_on_a_companions_place_is_that_companion(monkeypatch):
    """A twin walks beside the target (a companion). The target is hidden; a second later the tracker gives the
    target's coasting id to a second box on the twin (two boxes, one body). Two people cannot stand in one place:
    that track is the twin's, and nobody is named. Without the rule the target's own track is taken back where
    the target could be, and the twin followed (TUD-Stadtmitte id 9: its track came back on a companion)."""
    HIDES, DOUBLE = int(FPS) // 2, int(FPS) // 2 + int(FPS)    # hidden after training; the second box 1 s later

    def people() -> list[Person]:
        return [Person(TARGET, -0.4, 3.0, 1.75), Person(TWIN, 0.4, 3.0, 1.75),
                Person(TARGET, 0.5, 3.0, 1.75, visible=False)]    # a second box on the twin, under the target's id

    def step(t: int, people: list[Person]) -> None:
        people[0].visible = t < HIDES
        people[2].visible = t >= DOUBLE

    ident, records = run(Scene(CAMERA, people()), DOUBLE + 10, step)
    assert TWIN in ident.memory.companions
    assert named(records, HIDES) == set()
    monkeypatch.setattr(IdentityRules, "known_others", lambda self, frame, memory: np.isin(
        frame.obs.track_ids, list(memory.companions)))
    _ident, records = run(Scene(CAMERA, people()), DOUBLE + 3, step)
    assert TARGET in named(records, DOUBLE)


@pytest.mark.parametrize("people", [1, 3])
def test_the_evidence_asked_of_a_candidate_grows_with_the_reachable_candidates(people: int):
    """After a loss, one reachable person who looks like the target is named after one window of clear views;
    among three reachable people whose looks do not refute them (the best winning by twice the margin) it is
    named only after the window times 1 + log2(3): the best of several alike people wins for a moment by chance
    far more often than one person beats nobody. Fails with one window whatever the number of candidates."""
    from workstation_side.identifier.frame import Frame
    from workstation_side.identifier.identity.evidence import Evidence
    from workstation_side.identifier.memory import TargetMemory

    icfg = CFG.identifier.identity
    evidence = Evidence(icfg.window_s, icfg.height_span_s)
    rules = IdentityRules(CFG.identifier, evidence, lambda memory, until_s: float("nan"))
    memory = TargetMemory(60, 0.1)
    memory.track_id = 99
    memory.where = Whereabouts(-5.0, np.array([3.0, 0.0]), np.zeros(2), np.eye(2) * 0.01)  # lost 5 s ago
    ids = np.arange(1, people + 1)
    boxes = np.array([[100.0 + 150 * k, 100.0, 160.0 + 150 * k, 400.0] for k in range(people)])
    xy = np.array([[3.0, -1.0 + k] for k in range(people)])
    scores = np.where(ids == 1, 0.7, 0.4)
    ones = np.ones(people, dtype=bool)
    named_at = None
    for f in range(1, 60):
        t = 0.1 + f / FPS
        evidence.update(t, ids, scores, ones)
        obs = Observation(np.zeros((480, 640, 3), np.uint8), None, ids, boxes)
        frame = Frame(f, t, obs, None, None, None, scores, np.zeros(people), ones, None, ones, xy,
                      np.repeat(np.eye(2)[None] * 0.01, people, axis=0))
        if rules.find(frame, memory) is not None:
            named_at = t - (0.1 + 1 / FPS)
            break
    span = icfg.window_s * (1 + np.log2(people))
    assert named_at is not None and span - 1.5 / FPS <= named_at <= span + 1.5 / FPS, named_at
