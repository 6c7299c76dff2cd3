"""Judging a following run: per-frame records from the simulator's truth and perception's verdict → the
row of the paper's Tables 2–5.

The evaluator is a client like any other: it reads ``sim/truth`` and ``target`` (matched by stamp;
a frame's truth and images share one), so it works the same in lockstep and over Zenoh. It never
looks inside perception: which true person the identifier names is found by matching the target's
box against the truth's visible boxes.

Definitions (docs/follow.md):

* **N** — frames from the selection (the first verdict that is not "waiting") until the target
  arrives (has walked its whole path).
* **N_m** — of those, frames in which the true target was among the identifier's people with a
  valid depth: the frames the paper gives its model. **Lost due to noise** = N − N_m.
* A frame is **successfully tracked** when the identifier's target is the true target or — when the
  true target is not visible enough to be detected (the oracle's own limits: unoccluded share,
  box height, range; and cut by the image's side to less width than a detector finds half the time,
  ``oracle.side_cut_share_50``) — when the identifier names nobody; never when it names someone else.
  **n** counts them over all N (heeler decides on frames without depth too), **n_m** over N_m;
  **lost by model** = N_m − n_m; rates n/N and n_m/N_m (the paper's "for model").
* **Success** (O): the target arrived; ``settle_s`` later the robot is inside the destination region,
  within ``arrive_distance_m`` of the target, the identifier's last named person is the true target,
  and the robot never collided.
"""

from __future__ import annotations

import collections
import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from common import messages as m
from common.config.sim import OracleSection
from workstation_side.detection.oracle import width_share
from workstation_side.perception.messages import has_target, state_name

ARRIVE_DISTANCE_M = 3.0   # the robot ends at most this far from the arrived target
SETTLE_S = 4.0            # judged this long after the target's arrival (the robot closes up)
MATCH_IOU = 0.3           # a box names a true person when it overlaps that person's visible box this much
ARRIVED_SLACK_M = 0.05    # the target has arrived when it walked its path up to this
TRUTH_TOLERANCE_NS = 15_000_000  # a live frame's truth is at most this far from its images' stamp


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of one box ``a`` with each row of ``b`` (u_min, v_min, u_max, v_max)."""
    return iou_matrix(np.asarray(a, dtype=np.float64).reshape(1, 4), b)[0]


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of each row of ``a`` (A, 4) with each row of ``b`` (B, 4): (A, B)."""
    a = np.asarray(a, dtype=np.float64)[:, None, :]
    b = np.asarray(b, dtype=np.float64).reshape(1, -1, 4)
    iw = np.clip(np.minimum(a[..., 2], b[..., 2]) - np.maximum(a[..., 0], b[..., 0]), 0, None)
    ih = np.clip(np.minimum(a[..., 3], b[..., 3]) - np.maximum(a[..., 1], b[..., 1]), 0, None)
    inter = iw * ih
    union = (a[..., 2] - a[..., 0]) * (a[..., 3] - a[..., 1]) + (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1]) - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1.0), 0.0)


def truth_boxes(truth: Any) -> tuple[np.ndarray, np.ndarray]:
    """Ids and visible boxes of the people the camera shows in a SimTruth."""
    rows = [(p.id, (p.u_min, p.v_min, p.u_max, p.v_max)) for p in truth.people if p.u_max > p.u_min]
    ids = np.array([r[0] for r in rows], dtype=np.int64)
    return ids, np.array([r[1] for r in rows], dtype=np.float64).reshape(-1, 4)


def who(box: np.ndarray, ids: np.ndarray, boxes: np.ndarray) -> int:
    """The true person a box shows (-1: nobody — a false positive)."""
    return int(whose(np.asarray(box, dtype=np.float64)[None, :], ids, boxes)[0])


def whose(shown: np.ndarray, ids: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """:func:`who` of each row of ``shown`` (B, 4) at once: one IoU matrix per frame, not one per box."""
    if not len(ids) or not len(shown):
        return np.full(len(shown), -1, dtype=np.int64)
    iou = iou_matrix(shown, boxes)
    k = np.argmax(iou, axis=1)
    return np.where(iou[np.arange(len(shown)), k] >= MATCH_IOU, ids[k], -1)


def detectable(p: Any, oracle: OracleSection, *, width: int = 640) -> bool:
    """Whether a detector could see this person: the oracle's deterministic limits, and — when the image's
    side cuts them — enough of their width in view that a detector finds them at least half the time
    (``oracle.side_cut_share_50``; a sliver at the edge is found by no real detector)."""
    unoccluded = p.visibility / p.in_image if p.in_image > 0 else 0.0
    return (p.u_max > p.u_min and unoccluded >= oracle.min_visibility and p.v_max - p.v_min >= oracle.min_box_height_px
            and p.distance_m <= oracle.max_distance_m and width_share(p, width) >= oracle.side_cut_share_50)


@dataclass
class FrameRecord:
    """One frame of a run, as judged."""

    frame: int
    time_s: float
    state: str
    named: int | None          # true id of the identifier's target (-1 someone unknown, None nobody)
    visible: bool              # the true target could be detected
    in_model: bool             # the true target was among the identifier's people with valid depth
    tracked: bool
    robot_xy: tuple[float, float]
    target_xy: tuple[float, float]
    people: list[dict] = field(default_factory=list)  # per person: truth id, features, measurements (plots)


@dataclass
class RunRow:
    """One run as a column of the paper's tables (plus what heeler adds)."""

    scenario: str
    features: int
    seed: int
    success: bool
    reason: str
    target_m: float
    robot_m: float
    robot_time_s: float
    mean_speed: float
    N: int
    N_m: int
    n: int
    n_m: int
    wrong: int               # frames naming someone else
    fps: float
    camera_fps: float        # frames judged per second (tracked_s = n / camera_fps)
    final_distance_m: float
    collisions: int
    sim_ms: float = math.nan  # simulator cost per frame (render, scan, kinematics), reported apart

    @property
    def status(self) -> str:
        return "O" if self.success else "X"

    @property
    def lost_model(self) -> int:
        return self.N_m - self.n_m

    @property
    def lost_noise(self) -> int:
        return self.N - self.N_m

    @property
    def lost(self) -> int:
        return self.N - self.n

    @property
    def rate(self) -> float:
        return self.n / self.N if self.N else math.nan

    @property
    def rate_model(self) -> float:
        return self.n_m / self.N_m if self.N_m else math.nan

    @property
    def tracked_s(self) -> float:
        return self.n / self.camera_fps

    @property
    def lost_s(self) -> float:
        return self.lost / self.camera_fps

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.update(status=self.status, lost_model=self.lost_model, lost_noise=self.lost_noise, rate=self.rate,
                 rate_model=self.rate_model)
        return d


@dataclass(frozen=True)
class Contact:
    """A collision as it began: when, with what (``wall`` or ``person:NAME``), how fast the robot was driving."""

    time_s: float
    what: str
    robot_speed: float  # m/s over the 0.3 s before (about 0: something walked into the standing robot)


class RunEvaluator:
    """Collects truth and verdicts of one run and judges it."""

    def __init__(self, oracle: OracleSection, *, camera_fps: float = 30.0, image_width: int = 640,
                 keep_people: bool = False, arrive_distance_m: float = ARRIVE_DISTANCE_M,
                 settle_s: float = SETTLE_S) -> None:
        self.oracle, self.camera_fps, self.image_width, self.keep_people = oracle, camera_fps, image_width, keep_people
        self.arrive_distance_m, self.settle_s = arrive_distance_m, settle_s
        self.records: list[FrameRecord] = []
        self._truth: collections.OrderedDict[int, Any] = collections.OrderedDict()
        self.first_truth: Any = None
        self.last_truth: Any = None
        self.selected_truth: Any = None
        self.arrived_truth: Any = None
        self.last_named: int | None = None
        self.after_arrival: list[int | None] = []  # who each verdict after the target's arrival named (None: nobody)
        self.unmatched = 0  # verdicts whose frame's truth never came
        # Before a selection, why none happened: verdicts, frames with detections, with people, target detectable.
        self.waiting = collections.Counter()
        self._moved: list[tuple[float, float]] = []  # (time, odometer) whenever the robot moved
        self.contacts: list[Contact] = []

    # -- inputs ------------------------------------------------------------------------------------
    def on_truth(self, truth: Any) -> None:
        self._truth[m.stamp_ns(truth.header.stamp)] = truth
        while len(self._truth) > 64:
            self._truth.popitem(last=False)
        if self.first_truth is None:
            self.first_truth = truth
        prev = self.last_truth
        self.last_truth = truth
        if prev is not None and truth.robot_travelled_m > prev.robot_travelled_m + 1e-4:
            self._moved.append((truth.sim_time_s, truth.robot_travelled_m))
        if prev is not None and truth.collisions > prev.collisions:
            self.contacts.append(Contact(float(truth.sim_time_s), str(truth.last_collision), self._robot_speed(truth)))
        if self.arrived_truth is None and self.selected_truth is not None and self._arrived(truth):
            self.arrived_truth = truth

    def _robot_speed(self, truth: Any, over_s: float = 0.3) -> float:
        """The robot's speed over the last ``over_s`` of truths (its odometer)."""
        early = next((t for t in self._truth.values() if t.sim_time_s >= truth.sim_time_s - over_s), truth)
        dt = truth.sim_time_s - early.sim_time_s
        return (truth.robot_travelled_m - early.robot_travelled_m) / dt if dt > 0 else 0.0

    def truth_of(self, stamp_ns: int) -> Any:
        """The truth of the frame stamped ``stamp_ns``: the same stamp in lockstep; from a live robot the
        nearest within ``TRUTH_TOLERANCE_NS`` (the truth is stamped at render time, the images just after)."""
        truth = self._truth.get(stamp_ns)
        if truth is None and self._truth:
            best = min(self._truth, key=lambda st: abs(st - stamp_ns))
            truth = self._truth[best] if abs(best - stamp_ns) <= TRUTH_TOLERANCE_NS else None
        return truth

    def on_target(self, msg: Any) -> FrameRecord | None:
        """A TargetState; judged against the truth of its frame (None when that truth is not here)."""
        truth = self.truth_of(m.stamp_ns(msg.header.stamp))
        if truth is None:
            self.unmatched += 1
            return None
        state = state_name(msg)
        if self.selected_truth is None:
            if state == "waiting":
                self._note_waiting(msg, truth)
                return None
            self.selected_truth = truth
        if self.arrived_truth is not None:
            self._note_named(msg, truth)
            return None
        rec = self._record(msg, truth, state)
        self.records.append(rec)
        return rec

    def on_detections(self, msg: Any) -> None:
        """A Detection2DArray: counted while nobody is selected, to say why (optional input)."""
        if self.selected_truth is None and len(msg.detections):
            self.waiting["detected"] += 1

    def _note_waiting(self, msg: Any, truth: Any) -> None:
        w = self.waiting
        w["verdicts"] += 1
        w["people"] += bool(len(msg.people))
        w["target detectable"] += detectable(truth.people[int(truth.target_id)], self.oracle, width=self.image_width)

    def why_not_selected(self) -> str:
        """Why no target was ever selected, in the words of the run's reason."""
        w = self.waiting
        if not w["verdicts"]:
            return "never selected: perception sent no verdict" + (
                f" ({self.unmatched} came without their frame's truth)" if self.unmatched else "")
        seen = f"the target was detectable in {w['target detectable']}"
        if not w["detected"] and not w["people"]:
            return f"never selected: no person detected in {w['verdicts']} frames ({seen})"
        return (f"never selected: a person detected in {w['detected']} and tracked in {w['people']} of "
                f"{w['verdicts']} frames, none chosen ({seen})")

    def _note_named(self, msg: Any, truth: Any) -> None:
        ids, boxes = truth_boxes(truth)
        named = who(np.array([msg.u_min, msg.v_min, msg.u_max, msg.v_max]), ids, boxes) if has_target(msg) else None
        self.after_arrival.append(named)
        if named is not None:
            self.last_named = named

    def _record(self, msg: Any, truth: Any, state: str) -> FrameRecord:
        ids, boxes = truth_boxes(truth)
        tid = int(truth.target_id)
        target = truth.people[tid]
        shown = np.array([[msg.u_min, msg.v_min, msg.u_max, msg.v_max]]
                         + [[p.u_min, p.v_min, p.u_max, p.v_max] for p in msg.people], dtype=np.float64)
        whom = whose(shown, ids, boxes).tolist()  # the target's box, then each person's
        named = whom[0] if has_target(msg) else None
        if named is not None:
            self.last_named = named
        visible = detectable(target, self.oracle, width=self.image_width)
        if msg.predicted:  # the tracker bridging a detector miss: on the target if its prediction is
            named = tid if (not visible or whom[0] == tid) else whom[0]
        in_model, people = False, []
        for p, pid in zip(msg.people, whom[1:]):
            if pid == tid and math.isfinite(p.distance_m):
                in_model = True
            if self.keep_people:
                people.append({"id": pid, "target": bool(p.is_target), "color": p.color, "height": p.height,
                               "location": p.location, "iou": p.iou, "height_m": p.height_m,
                               "angle_deg": p.angle_h_deg, "score": p.score})
        tracked = named == tid or (named is None and not visible)
        return FrameRecord(int(truth.frame), float(truth.sim_time_s), state, named, visible, in_model, tracked,
                           (truth.robot_x, truth.robot_y), (target.x, target.y), people)

    def _arrived(self, truth: Any) -> bool:
        return truth.target_walked_m >= truth.target_path_m - ARRIVED_SLACK_M

    # -- judging -----------------------------------------------------------------------------------
    @property
    def finished(self) -> bool:
        """The target arrived ``settle_s`` ago: the run can be judged."""
        a, last = self.arrived_truth, self.last_truth
        return a is not None and last is not None and last.sim_time_s - a.sim_time_s >= self.settle_s

    def row(self, *, scenario: str, features: int, seed: int, fps: float, sim_ms: float = math.nan) -> RunRow:
        recs, last = self.records, self.last_truth
        start = self.selected_truth or self.first_truth
        target = last.people[int(last.target_id)] if last is not None else None
        final = math.hypot(last.robot_x - target.x, last.robot_y - target.y) if target is not None else math.nan
        in_goal = last is not None and (last.goal_x_min <= last.robot_x <= last.goal_x_max
                                        and last.goal_y_min <= last.robot_y <= last.goal_y_max)
        reasons = []
        if self.selected_truth is None:
            reasons.append(self.why_not_selected())
        if self.arrived_truth is None:
            reasons.append("the target never arrived")
        if not in_goal:
            reasons.append("robot not in the destination region")
        if not final <= self.arrive_distance_m:
            reasons.append(f"robot {final:.1f} m from the target")
        if self.last_named != (int(last.target_id) if last is not None else None):
            reasons.append(f"following {'nobody' if self.last_named is None else f'person {self.last_named}'}")
        if last is not None and last.collisions:
            reasons.append(f"{last.collisions} collision(s), last with {last.last_collision}")
        end = self.arrived_truth or last
        target_m = (end.target_walked_m - start.target_walked_m) if start is not None and end is not None else math.nan
        robot_m, robot_s = self._travel(start)
        return RunRow(
            scenario=scenario, features=features, seed=seed, success=not reasons, reason="; ".join(reasons) or "ok",
            target_m=target_m, robot_m=robot_m, robot_time_s=robot_s,
            mean_speed=robot_m / robot_s if robot_s > 0 else math.nan, N=len(recs),
            N_m=sum(r.in_model for r in recs), n=sum(r.tracked for r in recs),
            n_m=sum(r.tracked and r.in_model for r in recs),
            wrong=sum(r.named is not None and r.named != int(self.selected_truth.target_id) for r in recs)
            if self.selected_truth is not None else 0,
            fps=fps, camera_fps=self._frame_rate(), final_distance_m=final,
            collisions=int(last.collisions) if last is not None else 0, sim_ms=sim_ms)

    def _frame_rate(self) -> float:
        """Frames judged per second of simulated time (the camera's rate in lockstep; live, what perception kept up with)."""
        recs = self.records
        if len(recs) < 2 or recs[-1].time_s <= recs[0].time_s:
            return self.camera_fps
        return (len(recs) - 1) / (recs[-1].time_s - recs[0].time_s)

    def _travel(self, start: Any) -> tuple[float, float]:
        """The robot's odometer and time from its first to its last movement after the selection."""
        t0 = start.sim_time_s if start is not None else 0.0
        moved = [(t, d) for t, d in self._moved if t >= t0]
        if not moved:
            return 0.0, 0.0
        base = start.robot_travelled_m if start is not None else 0.0
        return moved[-1][1] - base, moved[-1][0] - moved[0][0]
