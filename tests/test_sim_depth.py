"""Simulated depth against what a structured-light sensor does, and against a real Kinect frame."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np
import pytest
from sim_util import scenario_dict, standing, world_of

from common.codecs import ImageCodec
from common.config import load_config
from robot_side.sim.depth_sensor import BASELINE_M
from robot_side.sim.rig import TrailRig
from robot_side.sim.world import SimWorld

DATA = Path(os.environ.get("HEELER_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"))
REAL_DEPTH = DATA / "pcl_five_people" / "depth_mm.png"
STEP = 0.00285  # the default depth_disparity_step (1/m)


def test_depth_comes_in_disparity_steps_that_grow_with_the_square_of_the_distance():
    world = world_of(scenario_dict([standing("A", 13.0, 7.3)]), seed=3)
    d = world.render(1).depth_mm.astype(np.float64)
    mm = d[d > 0]
    on_grid = 1000.0 / (np.round(1000.0 / mm / STEP) * STEP)
    assert np.abs(mm - on_grid).max() <= 0.51  # every value is 1 / (n · step), rounded to mm: quantised disparity
    near, far = np.unique(d[(d > 1900) & (d < 2100)]), np.unique(d[(d > 3900) & (d < 4100)])
    step_near, step_far = np.median(np.diff(near)), np.median(np.diff(far))
    assert 9 < step_near < 14 and 40 < step_far < 52  # ≈ step · z²: 11 mm at 2 m, 46 mm at 4 m (the Kinect's)
    assert 3.3 < step_far / step_near < 4.7


def _equal_neighbours(**sensors: float) -> float:
    """Share of horizontally adjacent valid floor pixels (3–4.8 m ahead, one true depth per row) that read the
    same depth."""
    world = world_of(scenario_dict([standing("A", 25.0, 7.3)], sensors=sensors), seed=3)
    d = world.render(1).depth_mm[400:480, 240:400].astype(np.int64)
    both = (d[:, 1:] > 0) & (d[:, :-1] > 0)
    return float((d[:, 1:] == d[:, :-1])[both].mean())


def test_noise_is_spatially_correlated_like_the_sensors_matching_window():
    correlated, independent = _equal_neighbours(), _equal_neighbours(depth_noise_px=0.0)
    assert correlated > 0.75 and independent < correlated - 0.15  # flat patches of one value, not salt and pepper


def test_the_projector_shadows_the_floor_right_of_a_person_not_left_of_them():
    world = world_of(scenario_dict([standing("A", 12.0, 7.3)]), seed=3)  # 2 m ahead, the floor behind him
    f = world.render(1)
    fx, fy, cy = 320.0 / np.tan(np.radians(30.0)), 240.0 / np.tan(np.radians(24.75)), 239.5
    right, left = [], []
    for v in range(405, 470, 2):
        cols = np.flatnonzero(f.ids[v] == 0)
        floor_z = 1.47 * fy / (v - cy)
        width = fx * BASELINE_M * (1.0 / 2.0 - 1.0 / floor_z)  # where the projector's ray over him lands
        e = cols.max()
        right.append(f.depth_mm[v, e + 3:e + int(width) - 1])
        left.append(f.depth_mm[v, cols.min() - int(width) + 1:cols.min() - 3])
    assert (np.concatenate(right) == 0).mean() > 0.9
    assert (np.concatenate(left) == 0).mean() < 0.2


def test_dark_cloth_returns_less_infrared():
    holes = {}
    for shirt in ("white", "black"):
        g = world_of(scenario_dict([standing("A", 13.0, 7.3, shirt=shirt)]), seed=3).render(1)
        shirt_px = g.depth_mm[200:300][g.ids[200:300] == 0]
        holes[shirt] = float((shirt_px == 0).mean())
    assert holes["black"] > holes["white"] + 0.05


def test_depth_is_invalid_out_of_range():
    far = world_of(scenario_dict([standing("A", 13.0, 7.3)], robot=(2.0, 7.3, 0.0)), seed=3).render(1)
    assert np.all(far.depth_mm[far.depth_mm > 0] <= 8000 * 1.05)  # beyond the valid range is 0
    assert far.depth_mm[far.depth_mm > 0].min() >= 600


@pytest.mark.skipif(not REAL_DEPTH.is_file(), reason="needs ../shared/data/pcl_five_people (set HEELER_DATA)")
def test_png_compresses_simulated_depth_about_as_much_as_a_real_kinect_frame():
    cfg = load_config(None)
    codec = ImageCodec.from_config(cfg.codecs)
    real = cv2.imread(str(REAL_DEPTH), cv2.IMREAD_UNCHANGED)
    real_ratio = real.nbytes / len(codec.encode_depth(real))
    world = SimWorld.from_config(cfg, scenario="corridor_blue", seed=0)
    rig = TrailRig(world, distance_m=2.0)
    ratios, holes = [], []
    for t in (4.0, 16.0, 28.0):
        world.advance(t - world.time_s)
        rig.place()
        d = world.render(1).depth_mm
        ratios.append(d.nbytes / len(codec.encode_depth(d)))
        holes.append(float((d == 0).mean()))
    ratio = float(np.mean(ratios))
    assert abs(ratio / real_ratio - 1.0) < 0.3, (ratio, real_ratio)
    assert 0.05 < np.mean(holes) < 0.4  # the real frame: 22 % invalid


def _numpy_depth(z, col0, fb, holes, chance, noise, sigma_k, step, inv_min, inv_max):
    """The sensor model as whole-image numpy/OpenCV passes (what robot_side.sim.depth_kernels fuses)."""
    returned = z < 1000.0
    inv = np.divide(1.0, z, out=np.zeros_like(z), where=returned)
    proj = np.where(returned, np.arange(col0, col0 + z.shape[1], dtype=np.float32)[None, :] + fb * inv,
                    -np.inf).astype(np.float32)
    reach = np.maximum.accumulate(np.concatenate([np.full((z.shape[0], 1), -np.inf, np.float32), proj[:, :-1]],
                                                 axis=1), axis=1)
    kernel = np.ones((3, 3), np.uint8)
    invalid = ~returned | (reach > proj + 0.5) | ((cv2.dilate(inv, kernel) - cv2.erode(inv, kernel)) > 0.05)
    invalid |= holes < chance
    measured = noise * np.float32(sigma_k) + inv
    measured = np.rint(measured * np.float32(1.0 / step)) * np.float32(step)
    invalid |= (measured > np.float32(inv_min)) | (measured < np.float32(inv_max))
    with np.errstate(divide="ignore"):
        mm = (np.float32(1000.0) / np.where(invalid, np.float32(np.inf), measured) + np.float32(0.5))
    return mm.astype(np.uint16)


def test_the_compiled_sensor_pass_gives_what_the_whole_image_formulas_give():
    from robot_side.sim import depth_kernels

    rng = np.random.default_rng(5)
    z = np.repeat(np.repeat(rng.uniform(0.4, 6.0, (12, 16)), 8, axis=0), 8, axis=1).astype(np.float32)
    z[20:40, 50:70] = 1000.0  # glass: no return
    ids = np.full(z.shape, -1, np.int16)
    ids[60:90, 30:60] = 1
    holes = rng.integers(0, 256, z.shape).astype(np.uint8)
    columns = rng.integers(0, 40, 37 + z.shape[1]).astype(np.uint8)  # per image column; the window starts at 37
    by_id = np.array([-1, 200], np.int32)
    chance = np.where(ids == 1, 200, columns[None, 37:])
    noise = rng.normal(size=z.shape).astype(np.float32)
    args = (37, 43.5, holes, noise, 0.0015, 0.00285, 1 / 0.4, 1 / 8.0)
    out = np.empty(z.shape, np.uint16)
    depth_kernels.measure_window(z, 37, 43.5, True, holes, columns, ids, by_id, noise, 0.0015, 0.00285, 1 / 0.4,
                                 1 / 8.0, np.zeros(4, np.int64), out)
    want = _numpy_depth(z, args[0], args[1], holes, chance, noise, *args[4:])
    assert (out > 0).mean() > 0.15 and (out == 0).mean() > 0.05  # both kinds of pixel are there
    assert np.array_equal(out, want)
