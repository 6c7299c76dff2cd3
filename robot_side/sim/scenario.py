"""Scenarios: who walks where in which shirt, what the light and the sensors are like, and a seed.

A scenario is a TOML file (``configs/scenarios/<name>.toml``) validated by the same
loader as heeler's config, so an error names the file, the key, the value and what is
allowed. :func:`load_scenario` also checks it against the floor plan (the robot must
start in free space, paths may not walk through walls) and applies the seeded per-run
variation (positions, timings, speeds), so seed n of a scenario is always the same run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np

from common.config.loader import build, load_toml, section, setting, table_list
from common.errors import ConfigError
from robot_side.sim import colors
from robot_side.sim.floorplan import FloorPlan, floor_plan
from robot_side.sim.lighting import LightLevels

REPO_SCENARIOS = Path(__file__).resolve().parents[2] / "configs" / "scenarios"

Role = Literal["target", "volunteer", "crosser", "occluder", "passerby", "other"]
ColorSpec = str | tuple[float, float, float]


@dataclass(frozen=True)
class PersonSpec:
    """One person: body, clothes and walk."""

    name: str = setting(doc="Name used by `target` and in the truth (A, B, C, ...)", min_len=1)
    path: tuple[tuple[float, ...], ...] = setting(
        doc="Waypoints [x, y] or [x, y, pause_s] in metres; the first is where the person starts", min_len=1)
    role: Role = setting("passerby", doc="What the person does in the scenario")
    height_cm: float = setting(170.0, ge=100.0, le=220.0, unit="cm", doc="Standing height (top of the head)")
    shirt: ColorSpec = setting("gray", doc="Shirt color: a name or [hue_deg, saturation, value]")
    trousers: ColorSpec = setting("jeans", doc="Trousers color: a name or [hue_deg, saturation, value]")
    skin: str = setting("light", doc="Skin tone: light, medium, dark")
    hair: str = setting("black", doc="Hair color: black, brown, blond, gray")
    speed: float = setting(0.9, gt=0.0, le=3.0, unit="m/s", doc="Walking speed")
    start_s: float = setting(0.0, ge=0.0, le=3600.0, unit="s", doc="When the person starts walking the path")
    yaw_deg: float | None = setting(None, doc="Facing while standing before walking (default: along the first leg)")
    sway_cm: float = setting(2.0, ge=0.0, le=8.0, unit="cm", doc="Half the up-and-down motion of the body while walking")
    build_scale: float = setting(1.0, ge=0.7, le=1.4, doc="Width of shoulders and hips relative to an average build")
    vary: bool = setting(True, doc="Apply the seeded per-run variation to this person")

    def __post_init__(self) -> None:
        for i, p in enumerate(self.path):
            if len(p) not in (2, 3):
                raise ValueError(f"path[{i}] = {list(p)}: expected [x, y] or [x, y, pause_s]")
            if len(p) == 3 and p[2] < 0:
                raise ValueError(f"path[{i}] = {list(p)}: pause_s must be >= 0")
        colors.resolve(self.shirt, colors.CLOTHES, "shirt")
        colors.resolve(self.trousers, colors.CLOTHES, "trousers")
        colors.resolve(self.skin, colors.SKIN, "skin")
        colors.resolve(self.hair, colors.HAIR, "hair")


@dataclass(frozen=True)
class RobotStart:
    """Where the robot starts."""

    x: float = setting(1.4, doc="Start x", unit="m")
    y: float = setting(0.9, doc="Start y", unit="m")
    yaw_deg: float = setting(45.0, ge=-360.0, le=360.0, unit="deg", doc="Start heading (0 = +x, counter-clockwise)")


@dataclass(frozen=True)
class GoalSpec:
    """The destination region: the run succeeds when the robot ends inside it following the target."""

    x_min: float = setting(27.0, doc="Region x from", unit="m")
    y_min: float = setting(6.2, doc="Region y from", unit="m")
    x_max: float = setting(31.5, doc="Region x to", unit="m")
    y_max: float = setting(8.4, doc="Region y to", unit="m")

    def __post_init__(self) -> None:
        if self.x_min >= self.x_max or self.y_min >= self.y_max:
            raise ValueError("goal: x_min < x_max and y_min < y_max are required")

    def contains(self, x: float, y: float) -> bool:
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max


@dataclass(frozen=True)
class LightingSpec:
    """Illumination: uniform in the lab, sunlight fading from the glass in the corridor."""

    lab: float = setting(1.0, ge=0.05, le=3.0, doc="Ambient light level in the lab")
    corridor: float = setting(0.8, ge=0.05, le=3.0, doc="Ambient (artificial) light level in the corridor")
    rooms: float = setting(0.75, ge=0.05, le=3.0, doc="Ambient light level in the side rooms")
    sun: float = setting(0.9, ge=0.0, le=5.0, doc="Sunlight at the glass (0 = evening, no sun)")
    sun_decay_m: float = setting(7.0, gt=0.1, le=100.0, unit="m", doc="Sunlight falls to 1/e this far from the glass")
    outside: float = setting(2.4, ge=0.0, le=10.0, doc="Brightness seen through the glass (> 1 saturates: glare)")
    glare: float = setting(0.25, ge=0.0, le=2.0, doc="Veiling glare added around bright glass in the image")
    auto_exposure: bool = setting(True, doc="The camera adapts its exposure to the mean brightness of the view")

    def levels(self) -> LightLevels:
        return LightLevels(self.lab, self.corridor, self.rooms, self.sun, self.sun_decay_m, self.outside,
                           self.glare, self.auto_exposure)


@dataclass(frozen=True)
class SensorSpec:
    """Sensor noise of this scenario (the [sim] noise switch turns all of it off)."""

    depth_sigma_k: float = setting(0.0015, ge=0.0, le=0.05, unit="1/m",
                                   doc="Depth noise std = k·z² (Astra-like: 1.5 mm at 1 m, 13.5 mm at 3 m), "
                                       "as disparity noise of std k in 1/z")
    depth_disparity_step: float = setting(0.00285, ge=0.0, le=0.05, unit="1/m",
                                          doc="Quantisation of 1/z: depth comes in steps of this·z² (the Kinect frame "
                                              "of pcl_five_people: 11 mm at 2 m, 46 mm at 4 m); 0 = none")
    depth_noise_px: float = setting(2.5, ge=0.0, le=50.0, unit="px",
                                    doc="Correlation length of the depth noise and of the holes (the sensor's "
                                        "matching window); 0 = independent pixels")
    depth_min_m: float = setting(0.6, ge=0.0, le=5.0, unit="m", doc="Depth below this is invalid (0)")
    depth_max_m: float = setting(8.0, gt=0.5, le=20.0, unit="m", doc="Depth beyond this is invalid (0)")
    depth_holes: float = setting(0.01, ge=0.0, le=1.0, doc="Probability of a random hole per pixel")
    depth_sun_holes: float = setting(0.25, ge=0.0, le=1.0, doc="Extra hole probability at full sunlight (IR washed out)")
    depth_dark_holes: float = setting(0.12, ge=0.0, le=1.0, doc="Extra hole probability on black cloth (low IR return)")
    depth_shadow: bool = setting(True, doc="Invalid band beside foreground edges (projector/camera baseline)")
    depth_dropout: float = setting(0.02, ge=0.0, le=1.0,
                                   doc="Probability per frame of a large invalid region (sensor glitch)")
    color_noise: float = setting(3.0, ge=0.0, le=40.0, doc="Std of additive color noise (8-bit levels)")
    color_blur_px: float = setting(1.0, ge=0.0, le=10.0, unit="px",
                                   doc="Std of the Gaussian blur of the color camera's optics and demosaicing; 0 = sharp")
    lidar_sigma: float = setting(0.006, ge=0.0, le=0.2, doc="LiDAR range noise std as a fraction of the range")
    lidar_dropout: float = setting(0.01, ge=0.0, le=1.0, doc="Probability that a LiDAR beam returns nothing")
    lidar_glass_pass: float = setting(0.8, ge=0.0, le=1.0, doc="Probability that a LiDAR beam passes through glass")


@dataclass(frozen=True)
class VariationSpec:
    """How much each seed moves things (uniform ± ranges), so 13 runs are 13 different runs."""

    position_m: float = setting(0.12, ge=0.0, le=2.0, unit="m", doc="Waypoint jitter of walking people")
    standing_m: float = setting(0.3, ge=0.0, le=3.0, unit="m", doc="Jitter of people who only stand")
    timing_s: float = setting(0.3, ge=0.0, le=30.0, unit="s", doc="Jitter of start times")
    speed_frac: float = setting(0.05, ge=0.0, le=0.5, doc="Relative jitter of walking speeds")


@dataclass(frozen=True)
class ScenarioFile:
    """A scenario as written in TOML."""

    name: str = setting(doc="Scenario name", min_len=1)
    target: str = setting(doc="Name of the person the robot should follow", min_len=1)
    description: str = setting("", doc="What happens in this scenario")
    seed: int = setting(1, ge=0, le=2**31 - 1, doc="Default seed (the config's [sim] seed overrides it)")
    duration_s: float = setting(45.0, gt=0.0, le=3600.0, unit="s", doc="Length of a run")
    map: str = setting("paper_fig9", doc="Floor plan")
    robot: RobotStart = section(RobotStart, doc="Robot start pose")
    goal: GoalSpec = section(GoalSpec, doc="Destination region")
    lighting: LightingSpec = section(LightingSpec, doc="Illumination")
    sensors: SensorSpec = section(SensorSpec, doc="Sensor noise")
    variation: VariationSpec = section(VariationSpec, doc="Seeded per-run variation")
    people: tuple[PersonSpec, ...] = table_list(PersonSpec, doc="People", min_len=1)

    def __post_init__(self) -> None:
        names = [p.name for p in self.people]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"people: the name(s) {', '.join(dup)} appear more than once")
        if self.target not in names:
            raise ValueError(f'target = "{self.target}": no person of that name; people are {", ".join(names)}')


@dataclass(frozen=True)
class Scenario:
    """A validated scenario for one seed: the file's content with the seed's variation applied."""

    spec: ScenarioFile
    seed: int
    plan: FloorPlan
    people: tuple[PersonSpec, ...]
    source: str = ""
    target_index: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "target_index", [p.name for p in self.people].index(self.spec.target))

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def target(self) -> PersonSpec:
        return self.people[self.target_index]


def scenario_names() -> list[str]:
    """Names of the scenarios shipped in configs/scenarios/."""
    return sorted(p.stem for p in REPO_SCENARIOS.glob("*.toml"))


def scenario_path(name_or_path: str) -> Path:
    """A scenario name (configs/scenarios/<name>.toml) or a path to a TOML file."""
    p = Path(name_or_path).expanduser()
    if p.suffix == ".toml" or "/" in name_or_path:
        return p
    for folder in (Path.cwd() / "configs" / "scenarios", REPO_SCENARIOS):
        candidate = folder / f"{name_or_path}.toml"
        if candidate.is_file():
            return candidate
    raise ConfigError("[sim]", "scenario", f'= "{name_or_path}": no such scenario; known: {", ".join(scenario_names())}')


def load_scenario(name_or_path: str, *, seed: int | None = None) -> Scenario:
    """Read, validate and vary a scenario; ``seed`` None keeps the file's own seed."""
    path = scenario_path(name_or_path)
    spec = build(ScenarioFile, load_toml(path), path=str(path), base_dir=path.parent)
    return make_scenario(spec, seed=seed, source=str(path))


def make_scenario(spec: ScenarioFile, *, seed: int | None = None, source: str = "scenario") -> Scenario:
    """Check ``spec`` against its floor plan and apply the variation of ``seed``."""
    plan = floor_plan(spec.map, source=source)
    _check_against_plan(spec, plan, source)
    run_seed = spec.seed if seed is None else seed
    people = vary_people(spec.people, spec.variation, run_seed)
    return Scenario(spec, run_seed, plan, people, source)


def _check_against_plan(spec: ScenarioFile, plan: FloorPlan, source: str) -> None:
    r = spec.robot
    if plan.wall_distance(r.x, r.y) < 0.2:
        raise ConfigError(source, "robot", f"= ({r.x}, {r.y}): the robot starts inside or against a wall")
    for i, person in enumerate(spec.people):
        pts = [(p[0], p[1]) for p in person.path]
        for k, (a, b) in enumerate(zip(pts, pts[1:])):
            hit = plan.crossing(a, b)
            if hit is not None:
                raise ConfigError(source, f"people[{i}].path",
                                  f"{person.name}: the walk from {list(a)} to {list(b)} (leg {k + 1}) crosses a wall "
                                  f"near ({hit[0]:.2f}, {hit[1]:.2f}); go through a doorway")


def vary_people(people: tuple[PersonSpec, ...], var: VariationSpec, seed: int) -> tuple[PersonSpec, ...]:
    """The people of one seed: waypoints, start times and speeds jittered (seed 0 of a person = its index)."""
    out = []
    for i, p in enumerate(people):
        if not p.vary:
            out.append(p)
            continue
        rng = np.random.default_rng([seed, i, 0x5EED])
        amp = var.standing_m if len(p.path) == 1 else var.position_m
        path = tuple((pt[0] + rng.uniform(-amp, amp), pt[1] + rng.uniform(-amp, amp), *pt[2:]) for pt in p.path)
        out.append(replace(p, path=path,
                           start_s=max(0.0, p.start_s + rng.uniform(-var.timing_s, var.timing_s)),
                           speed=p.speed * (1.0 + rng.uniform(-var.speed_frac, var.speed_frac))))
    return tuple(out)


def path_length(person: PersonSpec) -> float:
    """Length of a person's walk (m)."""
    pts = [(p[0], p[1]) for p in person.path]
    return float(sum(math.dist(a, b) for a, b in zip(pts, pts[1:])))
