"""The simulated world of the ``mujoco`` backend: table, objects, a Franka Panda, a camera.

The world frame is the robot's, as in the ``pybullet`` backend: the arm's base stands at
the origin on the table top. The Panda is the MJCF model shipped beside this module
(``panda_mjcf/panda.xml``: Franka's published kinematics, primitive contact shapes, joint
position servos within the arm's torque limits, and a force-limited gripper servo on the
two fingers coupled like the hand's rack). The table and the objects of a scene file (at
their true positions) are added to it, and everything runs headless: the overhead
camera is rendered offscreen (``MUJOCO_GL=egl`` unless set otherwise) and only when an
image is asked for.

The world moves the arm (damped least-squares inverse kinematics inside the joint
limits, transit, straight descents), drives the gripper with a chosen grip force, reads
the contacts (which finger touches what, the force a support takes) and reports where
the objects are.
"""

from __future__ import annotations

import itertools
import logging
import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from glide_plan.errors import ExecutorError
from glide_plan.execution.backends.pybullet_world import BIN_RGBA, mass_of
from glide_plan.execution.backends.verify import BinPlace, BodyState
from glide_plan.execution.palette import PALETTE
from glide_plan.execution.poses import quaternion_xyzw, top_down_rotation
from glide_plan.execution.targets import TargetPlan
from grounding.demos.demo_folder import Scene
from perception.geometry.camera import PinholeCamera
from perception.geometry.shapes import BIN_FLOOR_M, ObjectShape

logger = logging.getLogger(__name__)

#: The Panda model (MJCF) shipped with the backend.
MODEL_XML = Path(__file__).resolve().parent / "panda_mjcf" / "panda.xml"
#: The fingertip pads' geoms in the model.
PADS = ("left_pad", "right_pad")
#: The gripper's actuator (a position servo on the mean finger travel, metres).
GRIPPER = 7
#: Height of the overhead camera above the world origin (m), as in the pybullet world.
CAMERA_HEIGHT_M = 3.0
#: Its image's width and height (pixels): 2.2 mm of the table a pixel (at 320 pixels, a
#: pixel's 4.3 mm left a 7 cm plate's position 3-5 mm off, most of the 5 mm its sides
#: leave between the Panda's fingers).
CAMERA_PX = 640
#: Sliding, torsional and rolling friction of the objects (plastic on wood or rubber).
OBJECT_FRICTION = (0.8, 0.005, 0.0001)
REST = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785]
#: The arm upright, out of the overhead camera's view of the table.
UPRIGHT = [0.0, 0.0, 0.0, -0.1, 0.0, 0.1, 0.785]
#: The colours the simulator draws (named; see :mod:`glide_plan.execution.palette`).
COLOURS = PALETTE


def import_mujoco() -> Any:
    """The ``mujoco`` module, set to render offscreen with EGL unless told otherwise.

    Raises:
        ExecutorError: mujoco is not installed, or ``MUJOCO_GL`` names no rendering
            library mujoco knows.
    """
    if sys.platform.startswith("linux"):
        os.environ.setdefault("MUJOCO_GL", "egl")  # headless; elsewhere mujoco's own default
    try:
        import mujoco
    except ImportError as err:
        raise ExecutorError("the mujoco backend needs mujoco: pip install -e '.[sim]'") from err
    except RuntimeError as err:  # mujoco refuses an unknown MUJOCO_GL when imported
        raise ExecutorError(f"the mujoco backend cannot start: {err}") from err
    return mujoco


def _quat_wxyz(quat_xyzw: tuple[float, ...]) -> np.ndarray:
    x, y, z, w = quat_xyzw
    return np.array([w, x, y, z], dtype=float)


class World:
    """The simulation: the Panda model with the scene's table and objects, headless."""

    def __init__(self, plan: TargetPlan, scene: Scene) -> None:
        mj = import_mujoco()
        self.mj = mj
        self.world_from_table = np.asarray(plan.world_from_table)
        self.table_z = plan.table_z_m
        spec = mj.MjSpec.from_file(str(MODEL_XML))
        spec.body("link0").pos = [0.0, 0.0, self.table_z]
        centre = self.world_from_table[:3, 3]
        yaw = math.atan2(self.world_from_table[1, 0], self.world_from_table[0, 0])
        table = spec.worldbody.add_body(
            name="table",
            pos=[centre[0], centre[1], self.table_z - 0.02],
            quat=[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)],
        )
        wood = [0.75, 0.62, 0.45, 1.0]
        if scene.table.rect_m is not None:
            xmin, ymin, xmax, ymax = scene.table.rect_m
            table.add_geom(
                type=mj.mjtGeom.mjGEOM_BOX,
                pos=[(xmin + xmax) / 2, (ymin + ymax) / 2, 0.0],
                size=[(xmax - xmin) / 2, (ymax - ymin) / 2, 0.02],
                rgba=wood,
            )
        else:
            radius = scene.table.radius_m or 0.6
            # drawn round; its top is a box for the contacts (native box-box collisions)
            table.add_geom(
                type=mj.mjtGeom.mjGEOM_CYLINDER,
                size=[radius, 0.02, 0.0],
                rgba=wood,
                contype=0,
                conaffinity=0,
            )
            table.add_geom(
                type=mj.mjtGeom.mjGEOM_BOX, size=[radius, radius, 0.02], group=3, rgba=[0] * 4
            )
        # even light from above, so the camera sees the objects' own colours
        spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
        spec.visual.headlight.diffuse = [0.25, 0.25, 0.25]
        spec.visual.headlight.specular = [0.0, 0.0, 0.0]
        spec.worldbody.add_light(
            pos=[centre[0], centre[1], 3.0],
            dir=[0.0, 0.0, -1.0],
            type=mj.mjtLightType.mjLIGHT_DIRECTIONAL,
            diffuse=[0.45, 0.45, 0.45],
            specular=[0.0, 0.0, 0.0],
            castshadow=False,
        )
        turn = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        self.shapes: dict[str, ObjectShape] = {}
        for name, obj in scene.objects.items():
            shape = obj.shape_or_cube()
            world = self.world_from_table @ np.array(
                [obj.xy_m[0], obj.xy_m[1], shape.height_m / 2, 1.0]
            )
            body = spec.worldbody.add_body(name=f"object:{name}", pos=world[:3].tolist(), quat=turn)
            body.add_freejoint()
            kind, size = _geom_of(mj, shape)
            body.add_geom(
                name=f"object:{name}",
                type=kind,
                size=size,
                mass=mass_of(shape),
                friction=list(OBJECT_FRICTION),
                condim=4,
                rgba=list(COLOURS.get(obj.colour or "", (0.5, 0.5, 0.5, 1.0))),
            )
            self.shapes[name] = shape
        #: the bins (container locations), world frame: a tray on the table each
        self.bins: dict[str, BinPlace] = {}
        for name, shape in {**plan.containers, **scene.containers}.items():
            if name not in scene.locations:
                continue
            xy = scene.locations[name]
            at = self.world_from_table @ np.array([xy[0], xy[1], 0.0, 1.0])
            tray = spec.worldbody.add_body(
                name=f"bin:{name}",
                pos=[at[0], at[1], self.table_z + BIN_FLOOR_M / 2],
                quat=turn,
            )
            tray.add_geom(
                type=mj.mjtGeom.mjGEOM_BOX,
                size=[shape.size_m[0] / 2, shape.size_m[1] / 2, BIN_FLOOR_M / 2],
                rgba=list(BIN_RGBA),
            )
            self.bins[name] = BinPlace(
                (float(at[0]), float(at[1])), yaw, shape, floor_m=BIN_FLOOR_M
            )
        cam_fov = 26.0
        spec.worldbody.add_camera(
            name="overhead", pos=[centre[0], centre[1], CAMERA_HEIGHT_M], fovy=cam_fov
        )
        self.model = spec.compile()
        m = self.model
        self.data = mj.MjData(m)
        self.kin = mj.MjData(m)  # a scratch copy for inverse kinematics and clearance checks
        self.dt = float(m.opt.timestep)
        self.tool = m.site("tool").id
        self.pads = [m.geom(g).id for g in PADS]
        robot_bodies = {m.body(b).id for b in ("link0", "hand")} | {
            i for i in range(m.nbody) if m.body(i).name.startswith(("link", "left_", "right_"))
        }
        self.robot_geoms = {g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in robot_bodies}
        self.objects: dict[str, int] = {n: m.body(f"object:{n}").id for n in scene.objects}
        self.object_geom = {n: m.geom(f"object:{n}").id for n in scene.objects}
        self._qadr = {n: int(m.jnt_qposadr[m.body_jntadr[b]]) for n, b in self.objects.items()}
        self._vadr = {n: int(m.jnt_dofadr[m.body_jntadr[b]]) for n, b in self.objects.items()}
        self.lower = m.jnt_range[:7, 0] + 0.01
        self.upper = m.jnt_range[:7, 1] - 0.01
        self.data.qpos[:7] = REST
        self.data.ctrl[:7] = REST
        self.data.qpos[7:9] = 0.04
        self.set_gripper(0.08, 40.0)
        self._renderer: Any = None
        self.sim_s = 0.0
        mj.mj_forward(m, self.data)
        self.settle(0.5)

    def close(self) -> None:
        """Free the offscreen renderer, if one was made."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # --- stepping and commands -------------------------------------------------------

    def step(self, n: int = 1) -> None:
        """Advance the physics ``n`` steps with the current commands."""
        for _ in range(n):
            self.mj.mj_step(self.model, self.data)
        self.sim_s += n * self.dt

    def settle(self, t_s: float) -> None:
        """Let the physics run for ``t_s`` seconds with the current commands."""
        self.step(max(1, round(t_s / self.dt)))

    def command_arm(self, q: np.ndarray, qdot: np.ndarray | None = None) -> None:
        """Set the joint servos' targets (rad), leading by the velocity term if moving.

        The servos pull with ``kp (target - q) - kv qdot``: a target ahead by
        ``kv / kp * qdot`` cancels the lag a moving arm would have behind its path.
        """
        target = np.asarray(q, dtype=float)
        if qdot is not None:
            kp = self.model.actuator_gainprm[:7, 0]
            kv = -self.model.actuator_biasprm[:7, 2]
            target = target + kv / kp * qdot
        self.data.ctrl[:7] = target

    def set_gripper(self, width_m: float, force_n: float) -> None:
        """Command an opening between the fingers (m) and the grip force it may use (N).

        ``force_n`` is the squeeze each finger may push with; the servo acts on the mean
        finger travel, so its force limit is twice that.
        """
        self.data.ctrl[GRIPPER] = float(np.clip(width_m / 2, 0.0, 0.04))
        self.model.actuator_forcerange[GRIPPER] = (-2 * force_n, 2 * force_n)

    def finger_positions(self) -> list[float]:
        """Both fingers' travel from closed (m)."""
        return [float(self.data.qpos[7]), float(self.data.qpos[8])]

    # --- kinematics --------------------------------------------------------------------

    def joints(self) -> np.ndarray:
        """The arm's seven joint angles, shape ``(7,)``, radians."""
        return np.array(self.data.qpos[:7])

    def hand(self) -> np.ndarray:
        """The tool point's position, shape ``(3,)``, metres, world frame."""
        self.mj.mj_kinematics(self.model, self.data)
        return np.array(self.data.site_xpos[self.tool])

    def hand_rotation(self) -> np.ndarray:
        """The tool frame's rotation, shape ``(3, 3)``, world from tool."""
        self.mj.mj_kinematics(self.model, self.data)
        return np.array(self.data.site_xmat[self.tool]).reshape(3, 3)

    def _pose_error(self, q: np.ndarray, xyz: np.ndarray, goal_wxyz: np.ndarray) -> np.ndarray:
        """Position and rotation error (6,) of the tool point at joints ``q`` (world frame)."""
        mj, kin = self.mj, self.kin
        kin.qpos[:7] = q
        mj.mj_kinematics(self.model, kin)
        now = np.zeros(4)
        mj.mju_mat2Quat(now, kin.site_xmat[self.tool])
        conj = np.zeros(4)
        mj.mju_negQuat(conj, now)
        diff = np.zeros(4)
        mj.mju_mulQuat(diff, goal_wxyz, conj)
        if diff[0] < 0:
            diff = -diff
        e_rot = np.zeros(3)
        mj.mju_quat2Vel(e_rot, diff, 1.0)
        return np.concatenate([xyz - kin.site_xpos[self.tool], e_rot])

    def ik(
        self, xyz: np.ndarray, quat: tuple[float, ...], seed: list[float], local: bool = False
    ) -> np.ndarray:
        """Joint angles for a hand pose, inside the joint limits.

        Damped least squares from ``seed``; globally (``local`` False) the redundant
        joint is pulled towards the seed posture, so the answer stays on the seed's
        arm configuration (elbow up, the swing the seed chose).

        Args:
            xyz: the tool point, shape ``(3,)``, metres, world frame.
            quat: the hand's orientation ``(x, y, z, w)``.
            seed: joint angles to start from (and, globally, to stay near).
            local: a continuous step for a Cartesian path (no pull towards the seed).
        """
        start = np.clip(np.asarray(seed, dtype=float), self.lower, self.upper)
        goal = _quat_wxyz(quat)
        goal /= np.linalg.norm(goal)
        self.kin.qpos[:] = self.data.qpos
        rest = None if local else start.copy()
        return self._refine_ik(start, np.asarray(xyz, dtype=float), goal, 200, rest)

    def _refine_ik(
        self,
        q: np.ndarray,
        xyz: np.ndarray,
        goal_wxyz: np.ndarray,
        rounds: int,
        rest: np.ndarray | None,
    ) -> np.ndarray:
        mj, kin = self.mj, self.kin
        jacp = np.zeros((3, self.model.nv))
        jacr = np.zeros((3, self.model.nv))
        best, best_cost = q.copy(), float("inf")
        for _ in range(rounds):
            err = self._pose_error(q, xyz, goal_wxyz)
            e_m, e_rad = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
            if e_m + 0.05 * e_rad < best_cost:
                best, best_cost = q.copy(), e_m + 0.05 * e_rad
            if e_m < 1e-4 and e_rad < math.radians(0.1):
                break
            mj.mj_comPos(self.model, kin)  # the Jacobian needs the com-based quantities
            mj.mj_jacSite(self.model, kin, jacp, jacr, self.tool)
            jac = np.vstack([jacp[:, :7], jacr[:, :7]])
            free = np.ones(7, dtype=bool)
            dq = np.zeros(7)
            for _attempt in range(3):
                j_free = jac * free
                inv = j_free.T @ np.linalg.inv(j_free @ j_free.T + 1e-4 * np.eye(6))
                dq = inv @ err
                if rest is not None:
                    # the redundant motion towards the seed posture (null space)
                    dq += (np.eye(7) - inv @ j_free) @ (0.2 * (rest - q) * free)
                low, high = q <= self.lower + 1e-6, q >= self.upper - 1e-6
                stuck = (low & (dq < 0)) | (high & (dq > 0))
                if not (stuck & free).any():
                    break
                free &= ~stuck
            dq *= min(1.0, 0.2 / max(float(np.abs(dq).max()), 1e-12))
            q = np.clip(q + dq, self.lower, self.upper)
        return best

    # --- motion ------------------------------------------------------------------------

    def drive(self, goal: np.ndarray, speed_rad_s: float = 1.5) -> None:
        """Follow a straight joint-space path to ``goal`` at a bounded joint speed."""
        self.follow([goal], speed_rad_s)

    def follow(self, path: list[np.ndarray], speed_rad_s: float = 1.5) -> None:
        """Follow joint-space waypoints from the current joints in one smooth motion.

        One cosine profile times the whole path (the speed rises from and falls to
        zero once, ``speed_rad_s`` on average over the largest joint's travel), then
        the arm settles for 0.1 s.
        """
        points = [self.joints(), *(np.asarray(q, dtype=float) for q in path)]
        legs = [float(np.abs(b - a).max()) for a, b in itertools.pairwise(points)]
        total = sum(legs)
        n = max(8, int(total / (speed_rad_s * self.dt)))
        ends = np.cumsum(legs)

        def at(s: float) -> np.ndarray:
            k = min(int(np.searchsorted(ends, s)), len(legs) - 1)
            before = ends[k] - legs[k]
            u = 1.0 if legs[k] <= 0 else min(1.0, max(0.0, (s - before) / legs[k]))
            return np.asarray(points[k] + (points[k + 1] - points[k]) * u)

        previous = points[0]
        for i in range(1, n + 1):
            q = at(total * (0.5 - 0.5 * math.cos(math.pi * i / n)))
            self.command_arm(q, (q - previous) / self.dt)
            previous = q
            self.step()
        self.command_arm(points[-1])
        self.settle(0.1)

    def move(
        self, xyz: np.ndarray, quat: tuple[float, ...], seed: list[float] | None = None
    ) -> bool:
        """Transit to a hand pose, from an IK solution seeded near the arm's rest pose."""
        if seed is None:
            seed = list(REST)
            seed[0] = float(np.clip(math.atan2(xyz[1], xyz[0]), -2.8, 2.8))
        self.drive(self.ik(xyz, quat, seed))
        return bool(np.linalg.norm(self.hand() - xyz) < 0.01)

    def collides(self, q: np.ndarray, ignore: set[str], margin_m: float = 0.01) -> bool:
        """Whether the arm at joints ``q`` comes within ``margin_m`` of an object.

        Objects named in ``ignore`` (the one being grasped) do not count; the check
        runs on a scratch copy of the state.
        """
        mj, kin = self.mj, self.kin
        kin.qpos[:] = self.data.qpos
        kin.qpos[:7] = q
        mj.mj_kinematics(self.model, kin)
        for name, g in self.object_geom.items():
            if name in ignore:
                continue
            for r in self.robot_geoms:
                if mj.mj_geomDistance(self.model, kin, r, g, margin_m, None) < margin_m:
                    return True
        return False

    def plan_descent(
        self,
        above: np.ndarray,
        low: np.ndarray,
        quat: tuple[float, ...],
        ignore: set[str],
    ) -> tuple[list[float], list[np.ndarray]]:
        """An arm posture above ``low`` from which the straight descent hits nothing.

        Postures with the elbow swung about the shoulder-wrist line are tried (IK
        seeds) until the descent's waypoints (every 1 cm) keep 1 cm from every object
        but those in ``ignore``.

        Returns:
            The IK seed of the posture above, and the descent's joint waypoints
            (the default posture's when none is clear).
        """
        bearing = float(np.clip(math.atan2(above[1], above[0]), -2.8, 2.8))
        first: tuple[list[float], list[np.ndarray]] | None = None
        for swing in (0.0, 0.5, -0.5, 1.0, -1.0, 1.5, -1.5):
            seed = list(REST)
            seed[0] = float(np.clip(bearing - swing, -2.8, 2.8))
            seed[2] = swing
            q = self.ik(above, quat, seed)
            path = [q]
            steps = max(1, int(np.ceil(np.linalg.norm(low - above) / 0.01)))
            for u in np.linspace(0, 1, steps + 1)[1:]:
                path.append(self.ik(above + (low - above) * u, quat, path[-1].tolist(), True))
            if first is None:
                first = (seed, path)
            if not any(self.collides(w, ignore) for w in path):
                return seed, path
        assert first is not None
        logger.info("no posture clears the descent to %s", np.round(low, 3))
        return first

    def transit(self, end: np.ndarray, quat: tuple[float, ...], n: int = 10) -> bool:
        """Move at the height of ``end`` along an arc around the base (never over it).

        Radius and bearing from the base axis are interpolated, so the hand neither
        sags into the objects (as a joint-space path can) nor crosses the base.
        """
        start = self.hand()
        if np.hypot(start[0], start[1]) < 0.1:
            return self.move(end, quat)
        r0, r1 = np.hypot(start[0], start[1]), np.hypot(end[0], end[1])
        a0, a1 = math.atan2(start[1], start[0]), math.atan2(end[1], end[0])
        da = a1 - a0  # not wrapped: the arc never passes behind the base (joint 1's limit)
        rot = self.hand_rotation()
        yaw0 = math.atan2(rot[1, 0], rot[0, 0])
        goal = np.zeros(9)
        self.mj.mju_quat2Mat(goal, _quat_wxyz(quat))
        yaw1 = math.atan2(goal[3], goal[0])
        rel0 = math.atan2(math.sin(yaw0 - a0), math.cos(yaw0 - a0))
        rel1 = math.atan2(math.sin(yaw1 - a1), math.cos(yaw1 - a1))
        drel = math.atan2(math.sin(rel1 - rel0), math.cos(rel1 - rel0))
        lift = np.array([start[0], start[1], end[2]])
        path = [self.ik(lift, top_down(yaw0), self.joints().tolist(), True)]
        for u in np.linspace(0, 1, n + 1)[1:]:
            r, a = r0 + (r1 - r0) * u, a0 + da * u
            point = np.array([r * math.cos(a), r * math.sin(a), end[2]])
            path.append(self.ik(point, top_down(a + rel0 + drel * u), path[-1].tolist(), True))
        path.append(self.ik(end, quat, path[-1].tolist(), True))
        self.follow(path, 1.0)
        return bool(np.linalg.norm(self.hand() - end) < 0.01)

    def line(self, start: np.ndarray, end: np.ndarray, quat: tuple[float, ...], n: int = 8) -> bool:
        """A straight Cartesian motion (approach or retreat): IK every 1 cm or ``n`` times."""
        steps = max(n, int(np.ceil(np.linalg.norm(end - start) / 0.01)))
        path: list[np.ndarray] = []
        for u in np.linspace(0, 1, steps + 1)[1:]:
            seed = path[-1] if path else self.joints()
            path.append(self.ik(start + (end - start) * u, quat, seed.tolist(), True))
        self.follow(path, 0.5)
        return bool(np.linalg.norm(self.hand() - end) < 0.01)

    def upright(self) -> None:
        """Drive the arm upright, out of the overhead camera's view."""
        self.drive(np.array(UPRIGHT))

    # --- sensing -----------------------------------------------------------------------

    def _contacts(self, geom: int) -> list[tuple[int, float, np.ndarray]]:
        """The contacts of ``geom``: (other geom, normal force N, contact point (3,))."""
        mj, m, d = self.mj, self.model, self.data
        out = []
        force = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if geom not in (c.geom1, c.geom2) or c.exclude != 0:
                continue
            mj.mj_contactForce(m, d, i, force)
            other = int(c.geom2 if c.geom1 == geom else c.geom1)
            out.append((other, float(force[0]), np.array(c.pos)))
        return out

    def support_force_n(self, name: str) -> float:
        """Normal force between object ``name`` and everything but the robot (N)."""
        return sum(
            f for g, f, _ in self._contacts(self.object_geom[name]) if g not in self.robot_geoms
        )

    def finger_force_n(self, name: str) -> float:
        """The larger of the two fingers' normal forces on object ``name`` (N)."""
        contacts = self._contacts(self.object_geom[name])
        return max(sum(f for g, f, _ in contacts if g == pad) for pad in self.pads)

    def finger_contact_points(self, name: str) -> list[np.ndarray]:
        """Where the fingers touch object ``name`` (world frame, metres)."""
        return [p for g, _, p in self._contacts(self.object_geom[name]) if g in self.pads]

    def touching(self, name: str) -> bool:
        """Whether a finger touches object ``name``."""
        return any(g in self.pads for g, _, _ in self._contacts(self.object_geom[name]))

    def holding(self, name: str) -> bool:
        """Whether both fingers touch object ``name``."""
        touched = {g for g, _, _ in self._contacts(self.object_geom[name])}
        return all(p in touched for p in self.pads)

    def position(self, name: str) -> np.ndarray:
        """Where object ``name`` is, shape ``(3,)``, metres, world frame."""
        a = self._qadr[name]
        return np.array(self.data.qpos[a : a + 3])

    def speed_m_s(self, name: str) -> float:
        """How fast object ``name`` moves (m/s)."""
        a = self._vadr[name]
        return float(np.linalg.norm(self.data.qvel[a : a + 3]))

    def tilt_deg(self, name: str) -> float:
        """How far object ``name`` is tipped from standing on its base (degrees).

        A cube stands on any face (0-45 degrees); a sphere is never tipped.
        """
        a = self._qadr[name]
        rot = np.zeros(9)
        self.mj.mju_quat2Mat(rot, self.data.qpos[a + 3 : a + 7])
        shape = self.shapes[name]
        if shape.kind == "sphere":
            return 0.0
        if shape.kind == "box" and max(shape.size_m) - min(shape.size_m) < 1e-6:
            up = float(np.abs(rot.reshape(3, 3)[2, :]).max())  # whichever face it stands on
        else:
            up = float(rot[8])  # its own z: standing on its base
        return math.degrees(math.acos(float(np.clip(up, -1.0, 1.0))))

    def state(self, name: str) -> BodyState:
        """Object ``name``'s centre and tilt, world frame."""
        x, y, z = (float(v) for v in self.position(name))
        return BodyState((x, y, z), self.tilt_deg(name))

    def states(self) -> dict[str, BodyState]:
        """Every object's state, by body name."""
        return {n: self.state(n) for n in self.objects}

    def mass_kg(self, name: str) -> float:
        """The mass of object ``name`` (kg)."""
        return float(self.model.body_mass[self.objects[name]])

    # --- camera ------------------------------------------------------------------------

    def camera(self) -> PinholeCamera:
        """The overhead camera that sees the table (the model's ``overhead`` camera)."""
        centre = self.world_from_table[:2, 3]
        return PinholeCamera.looking_down(
            (float(centre[0]), float(centre[1])), CAMERA_HEIGHT_M, 26.0, CAMERA_PX
        )

    def image_bgr(self, cam: PinholeCamera) -> tuple[np.ndarray, np.ndarray]:
        """A camera image and the mask of the robot's own pixels (its self-filter).

        Rendered offscreen on first use (``MUJOCO_GL``, EGL by default).

        Raises:
            ExecutorError: no offscreen OpenGL context could be made.
        """
        mj = self.mj
        if self._renderer is None:
            try:
                self._renderer = mj.Renderer(self.model, cam.height_px, cam.width_px)
            except Exception as err:  # the GL libraries raise their own types
                raise ExecutorError(
                    f"the mujoco backend cannot render its camera image "
                    f"(MUJOCO_GL={os.environ.get('MUJOCO_GL')}: {err}); "
                    "run with --no-refine, or set MUJOCO_GL (egl, osmesa) before mujoco is "
                    "imported"
                ) from err
        r = self._renderer
        mj.mj_forward(self.model, self.data)
        r.disable_segmentation_rendering()
        r.update_scene(self.data, camera="overhead")
        rgb = np.array(r.render())
        r.enable_segmentation_rendering()
        r.update_scene(self.data, camera="overhead")
        seg = np.array(r.render())
        r.disable_segmentation_rendering()
        geom_type = int(mj.mjtObj.mjOBJ_GEOM)
        robot = np.isin(seg[:, :, 0], list(self.robot_geoms)) & (seg[:, :, 1] == geom_type)
        return np.ascontiguousarray(rgb[:, :, ::-1]), robot


def _geom_of(mj: Any, shape: ObjectShape) -> tuple[Any, list[float]]:
    """The MuJoCo geom type and size of an object's shape."""
    x, y, z = shape.size_m
    if shape.kind == "sphere":
        return mj.mjtGeom.mjGEOM_SPHERE, [x / 2, 0.0, 0.0]
    if shape.kind in ("cylinder", "plate"):
        return mj.mjtGeom.mjGEOM_CYLINDER, [x / 2, z / 2, 0.0]
    return mj.mjtGeom.mjGEOM_BOX, [x / 2, y / 2, z / 2]


def top_down(yaw: float) -> tuple[float, float, float, float]:
    """A top-down gripper orientation of ``yaw`` radians, quaternion ``(x, y, z, w)``."""
    return quaternion_xyzw(top_down_rotation(yaw))
