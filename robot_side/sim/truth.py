"""The ground truth of a frame as heeler_msgs/SimTruth: what an oracle and an evaluator need.

Per person: the visible box from the id buffer, the visibility (visible over unoccluded,
unclipped silhouette pixels), height, distance and pose; per run: the target, the robot's
pose and odometer, the destination region, the target's path length and progress, and
the collisions so far.

The message is built as the wire carries it: its float32 fields hold float32 values, so a
reader in the same process (the lockstep evaluator, an oracle handed it by reference) sees
exactly what a reader over Zenoh decodes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from common import messages as m
from robot_side.sim.people import PersonState
from robot_side.sim.render import Rendered

if TYPE_CHECKING:
    from robot_side.sim.world import SimWorld

PERSON = "heeler_msgs/msg/SimPerson"


def truth_message(world: "SimWorld", out: Rendered, states: list[PersonState], pose: tuple[float, float, float],
                  t: float, stamp_ns: int, frame: int) -> Any:
    person_t = m.msg_class(PERSON)
    people = []
    for i, (look, st, view) in enumerate(zip(world.looks, states, out.views)):
        box = view.box if view.visible_px else (0.0, 0.0, 0.0, 0.0)
        people.append(dict(
            id=i, u_min=box[0], v_min=box[1], u_max=box[2], v_max=box[3], visibility=view.visibility,
            height_m=look.height_m, distance_m=max(0.0, view.distance_m), x=st.x, y=st.y, yaw=st.heading,
            top_m=st.top_m, full_u_min=view.full_box[0], full_v_min=view.full_box[1], full_u_max=view.full_box[2],
            full_v_max=view.full_box[3], in_image=view.in_image, speed_mps=st.speed, walked_m=st.walked_m,
            role=look.role, name=look.name))
    narrow = m.float32_fields(PERSON)
    as_sent = np.array([[p[k] for k in narrow] for p in people], dtype=np.float32).reshape(-1, len(narrow)).tolist()
    people = [person_t(**{**p, **dict(zip(narrow, row))}) for p, row in zip(people, as_sent)]
    sc = world.scenario
    goal, robot = sc.spec.goal, world.robot
    target = sc.target_index
    return m.msg_class(m.SIM_TRUTH)(
        header=m.header(stamp_ns, world.cfg.camera.frame_id), frame=frame, target_id=target,
        robot_x=pose[0], robot_y=pose[1], robot_yaw=pose[2], people=people, sim_time_s=t, scenario=sc.name,
        seed=sc.seed, goal_x_min=goal.x_min, goal_y_min=goal.y_min, goal_x_max=goal.x_max, goal_y_max=goal.y_max,
        target_path_m=world.walks[target].length_m, target_walked_m=states[target].walked_m,
        robot_travelled_m=robot.travelled_m, collisions=len(robot.collisions),
        last_collision=robot.collisions[-1].what if robot.collisions else "")
