"""Rendering: geometry against the camera model, occlusion and visibility, what is rendered, determinism."""

from __future__ import annotations

import hashlib

import numpy as np
from sim_util import scenario_dict, standing, world_of

from common.camera import CameraModel, box_depth_m
from common.config import load_config
from robot_side.sim.body import Build, torso_shape

H_CAM = 1.47
FY = 240.0 / np.tan(np.radians(49.5 / 2))  # Astra default: 480 rows over 49.5°
CY = (480 - 1) / 2.0
CX = (640 - 1) / 2.0


def test_person_three_metres_ahead_has_the_box_top_and_depth_the_camera_model_predicts():
    world = world_of(scenario_dict([standing("A", 13.0, 7.3, height_cm=175.0)]), "sim.noise=false")
    f = world.render(1)
    p = f.truth.people[0]
    # Head top 1.75 m at 3 m: v = cy - (1.75 - 1.47)·fy/3 (pixel centres at integers, edges at ±0.5).
    expect_top = CY - (1.75 - H_CAM) * FY / 3.0
    assert abs(p.v_min - expect_top) <= 1.0
    assert abs((p.u_min + p.u_max) / 2 - 319.5) <= 1.0  # straight ahead
    assert p.visibility == p.in_image > 0.9  # nothing in front; only his feet are below the image
    # The centre of his back at chest height (1.25 m) is the body's distance minus the torso's half depth there.
    look = world.looks[0]
    shape = torso_shape(look.height_m, look.proportions)
    heights = np.linspace(shape.bottom_m, shape.top_m, len(shape.half_depth))
    v = int(round(CY + FY * (H_CAM - 1.25) / 3.0))
    back = 3.0 - float(np.interp(1.25, heights, shape.half_depth))
    assert abs(f.depth_mm[v, int(CX)] / 1000.0 - back) < 0.004  # the row's height is taken at 3 m, not at the back
    assert look.proportions == Build.of("A", 1.0)
    z = box_depth_m(f.depth_mm, np.array([[p.u_min, p.v_min, p.u_max, p.v_max]]))[0]
    assert 3.0 - 0.12 < z < 3.0 - 0.08  # the torso patch's median: the back (8–11 cm before his axis)
    model = CameraModel.from_config(load_config(None).camera)
    assert abs(model.heights_m(np.array([[p.u_min, p.v_min, p.u_max, p.v_max]]), np.array([3.0]))[0] - 1.75) < 0.01
    assert abs(p.distance_m - 3.0) < 1e-6
    # The id buffer marks exactly the person's pixels, and the box bounds them.
    ys, xs = np.nonzero(f.ids == 0)
    assert (xs.min() - 0.5, ys.min() - 0.5, xs.max() + 0.5, ys.max() + 0.5) == (p.u_min, p.v_min, p.u_max, p.v_max)
    assert np.all(f.depth_mm[f.ids == 0] < 3150) and np.all(f.depth_mm[f.ids == 0] > 2850)  # hands a bit ahead of him


def test_a_person_in_front_hides_the_one_behind_and_visibility_says_how_much():
    people = [standing("T", 14.0, 7.3), standing("O", 12.0, 7.3, height_cm=185.0)]
    behind = world_of(scenario_dict(people), "sim.noise=false").render(1).truth.people[0]
    assert behind.visibility < 0.05  # a taller person straight in front, nearer: hidden
    people = [standing("T", 14.0, 7.3), standing("O", 12.0, 7.0, height_cm=185.0)]
    half = world_of(scenario_dict(people), "sim.noise=false").render(1).truth.people[0]
    alone = world_of(scenario_dict(people[:1]), "sim.noise=false").render(1).truth.people[0]
    assert 0.2 < half.visibility < 0.85
    assert alone.visibility > 0.97
    # Occlusion takes the occluded side (the occluder stands to the right): the left edge stays, and right of
    # the occluder's left edge he shows only through gaps (between the occluder's arm and body).
    f = world_of(scenario_dict(people), "sim.noise=false").render(1)
    assert half.u_min == alone.u_min
    rows = np.flatnonzero((f.ids == 1).any(axis=1) & (f.ids == 0).any(axis=1))
    edge = np.argmax(f.ids[rows] == 1, axis=1)
    right_of = (f.ids[rows] == 0) & (np.arange(640)[None, :] > edge[:, None])
    assert right_of.sum() < 0.05 * (f.ids == 0).sum()


def test_walls_hide_people_and_the_image_border_cuts_visibility():
    # Someone in the lab, seen from the corridor through a wall: not visible at all.
    lab = world_of(scenario_dict([standing("L", 5.0, 3.0)], robot=(5.7, 7.3, -60.0)), "sim.noise=false")
    assert lab.render(1).truth.people[0].visibility == 0.0
    # Very near: the legs are below the image, so visibility and in_image fall together.
    near = world_of(scenario_dict([standing("N", 11.2, 7.3)]), "sim.noise=false").render(1).truth.people[0]
    assert 0.3 < near.visibility < 0.8 and abs(near.visibility - near.in_image) < 0.02


def test_color_depth_and_ids_come_from_the_same_surface_and_can_be_rendered_apart():
    people = [standing("A", 13.0, 7.3), standing("B", 15.0, 6.9, yaw_deg=90.0, shirt="black")]
    full = world_of(scenario_dict(people), seed=3).render(1)
    # The person's pixels in the depth image are the person's depth; elsewhere the wall, floor or ceiling.
    body = full.depth_mm[(full.ids == 0) & (full.depth_mm > 0)]
    assert 2750 < body.min() and body.max() < 3200  # his back at 2.9 m, his hands a little ahead of him
    assert full.ids.dtype == np.int16 and set(np.unique(full.ids)) == {-1, 0, 1}
    w = world_of(scenario_dict(people), seed=3)
    ids_only = w.renderer.render(w.pose(), w.looks, w.states(), 1, color=False, depth=False)
    assert ids_only.color is None and ids_only.depth_mm is None
    assert np.array_equal(ids_only.ids, full.ids) and ids_only.views == full.rendered.views
    w = world_of(scenario_dict(people), seed=3)
    color_only = w.renderer.render(w.pose(), w.looks, w.states(), 1, depth=False)
    depth_only = w.renderer.render(w.pose(), w.looks, w.states(), 1, color=False)
    assert np.array_equal(color_only.color, full.color) and np.array_equal(depth_only.depth_mm, full.depth_mm)


def _digest(frames) -> str:
    h = hashlib.sha256()
    for f in frames:
        h.update(f.color.tobytes())
        h.update(f.depth_mm.tobytes())
        h.update(f.ids.tobytes())
    return h.hexdigest()


def test_same_seed_same_frames_other_seed_other_frames():
    def run(seed: int):
        from robot_side.sim.world import SimWorld

        w = SimWorld.from_config(load_config(None), scenario="corridor_blue", seed=seed)
        out = []
        for _ in range(4):
            w.advance(2.0)
            out.append(w.render(123))
        return out

    a, b, c = run(5), run(5), run(6)
    assert _digest(a) == _digest(b)
    assert [f.truth for f in a] == [f.truth for f in b]
    assert _digest(a) != _digest(c)
    assert [(p.x, p.y) for p in a[-1].truth.people] != [(p.x, p.y) for p in c[-1].truth.people]


def test_color_and_depth_asked_for_in_regions_are_the_full_renders_there():
    from robot_side.sim.rig import TrailRig
    from robot_side.sim.world import SimWorld

    def world():
        w = SimWorld.from_config(load_config(None), scenario="corridor_blue", seed=2)
        w.advance(17.0)
        TrailRig(w, distance_m=2.0).place()
        return w

    w = world()
    full = w.renderer.render(w.pose(), w.looks, w.states(), 5)
    regions = [(0, 0, 30, 40), (600, 440, 640, 480)]  # corners: the image's own border
    for v in full.views:
        if v.visible_px:  # each person's torso band, as the identifier reads it
            u0, v0, u1, v1 = (int(c + 0.5) for c in v.box)
            regions.append((u0, v0 + (v1 - v0) // 5, u1, v0 + (v1 - v0) // 2))
            regions.append((u1, v0, u1 + 40, v1))  # beside them, where their projector shadow falls
    assert len(regions) >= 5
    w = world()
    part = w.renderer.render(w.pose(), w.looks, w.states(), 5, color_regions=regions, depth_regions=regions)
    for u0, v0, u1, v1 in regions:
        assert np.array_equal(part.color[v0:v1, u0:u1], full.color[v0:v1, u0:u1]), (u0, v0, u1, v1)
        assert np.array_equal(part.depth_mm[v0:v1, u0:u1], full.depth_mm[v0:v1, u0:u1]), (u0, v0, u1, v1)
    outside = np.ones(full.ids.shape, dtype=bool)
    for u0, v0, u1, v1 in regions:
        outside[v0:v1, u0:u1] = False
    assert not part.color[outside].any() and not part.depth_mm[outside].any()  # nothing where nothing was asked
    assert (full.depth_mm[outside] > 0).mean() > 0.5  # (a full render has depth there)
    assert np.array_equal(part.ids, full.ids) and part.views == full.views
