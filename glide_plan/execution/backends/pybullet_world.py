"""The simulated world of the ``pybullet`` backend: table, objects, a Franka Panda, a camera.

The world frame is the robot's: the arm's base stands at the origin on the table top.
The table, the objects of a scene file (at their true positions) and the Panda from
``pybullet_data`` are loaded headless. The world moves the arm (inverse kinematics,
transit, descent, grasp by friction only), reports where the objects are, and renders
the overhead camera's image.
"""

from __future__ import annotations

import itertools
import logging
import math
from typing import Any

import numpy as np

from glide_plan.errors import ExecutorError
from glide_plan.execution.backends.verify import BinPlace, BodyState
from glide_plan.execution.palette import PALETTE
from glide_plan.execution.poses import quaternion_xyzw, top_down_rotation
from glide_plan.execution.targets import Target, TargetPlan
from grounding.demos.demo_folder import Scene
from perception.geometry.camera import PinholeCamera
from perception.geometry.shapes import BIN_FLOOR_M, ObjectShape

logger = logging.getLogger(__name__)

ARM_JOINTS = list(range(7))
FINGERS = (9, 10)
EE_LINK = 11
#: Height of the overhead camera above the table (m).
CAMERA_HEIGHT_M = 3.0
#: Its image's width and height (pixels): 2.2 mm of the table a pixel (at 320 pixels, a
#: pixel's 4.3 mm left a 7 cm plate's position 3-5 mm off, most of the 5 mm its sides
#: leave between the Panda's fingers).
CAMERA_PX = 640
#: The fingers close this far above the object's centre (m): pads on its upper half.
GRASP_ABOVE_CENTRE_M = 0.01
#: The Panda's finger pads reach this far below the tool point (m).
PAD_BELOW_TOOL_M = 0.008
#: A round object's grip: the pads reach this far below its centre of mass (m) ...
PAD_BELOW_CENTRE_M = 0.005
#: ... and the fingertips stay this far above what it stands on (m).
TIP_CLEARANCE_M = 0.003


def grasp_above_centre_m(shape: ObjectShape) -> float:
    """How far above an object's centre the tool point is when the fingers hold it (m).

    A box is held :data:`GRASP_ABOVE_CENTRE_M` above its centre: its flat faces hold
    it square between the pads. A round object (cylinder, plate, sphere) touches each
    pad along a line or at a point, about which it can turn in the grip: the pads
    reach :data:`PAD_BELOW_CENTRE_M` below its centre of mass, the fingertips no
    closer than :data:`TIP_CLEARANCE_M` to its bottom.
    """
    if not shape.is_round:
        return GRASP_ABOVE_CENTRE_M
    lowest = PAD_BELOW_TOOL_M + TIP_CLEARANCE_M - shape.height_m / 2
    return max(lowest, min(GRASP_ABOVE_CENTRE_M, PAD_BELOW_TOOL_M - PAD_BELOW_CENTRE_M))


#: Mass of a simulated cube (a light plastic 6.5 cm cube).
CUBE_MASS_KG = 0.08
#: Density of the simulated objects: the light plastic cube's (kg/m^3).
DENSITY_KG_M3 = CUBE_MASS_KG / 0.065**3
#: Colour of a bin's tray.
BIN_RGBA = (0.35, 0.35, 0.38, 1.0)
REST = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785]
#: The arm upright, out of the overhead camera's view of the table.
UPRIGHT = [0.0, 0.0, 0.0, -0.1, 0.0, 0.1, 0.785]
#: The colours the simulator draws (named; see :mod:`glide_plan.execution.palette`).
COLOURS = PALETTE


def mass_of(shape: ObjectShape) -> float:
    """A simulated object's mass (kg): its volume at :data:`DENSITY_KG_M3`."""
    x, y, z = shape.size_m
    if shape.kind == "sphere":
        volume = math.pi / 6 * x**3
    elif shape.is_round:
        volume = math.pi / 4 * x * x * z
    else:
        volume = x * y * z
    return float(DENSITY_KG_M3 * volume)


def _import_pybullet() -> Any:
    try:
        import pybullet
        import pybullet_data
    except ImportError as err:
        raise ExecutorError("the pybullet backend needs pybullet: pip install -e '.[sim]'") from err
    return pybullet, pybullet_data


class World:
    """The simulation: pybullet connected headless (or with its window), the scene loaded."""

    def __init__(self, plan: TargetPlan, scene: Scene, gui: bool = False) -> None:
        self.p, data = _import_pybullet()
        p = self.p
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        p.setAdditionalSearchPath(data.getDataPath(), physicsClientId=self.client)
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        self.dt = 1.0 / 240.0
        p.setTimeStep(self.dt, physicsClientId=self.client)
        self.world_from_table = np.asarray(plan.world_from_table)
        self.table_z = plan.table_z_m
        radius = scene.table.radius_m or 0.6
        col = p.createCollisionShape(
            p.GEOM_CYLINDER, radius=radius, height=0.04, physicsClientId=self.client
        )
        vis = p.createVisualShape(
            p.GEOM_CYLINDER,
            radius=radius,
            length=0.04,
            rgbaColor=(0.75, 0.62, 0.45, 1),
            physicsClientId=self.client,
        )
        centre = self.world_from_table[:3, 3]
        p.createMultiBody(
            0, col, vis, [centre[0], centre[1], self.table_z - 0.02], physicsClientId=self.client
        )
        self.robot = p.loadURDF(
            "franka_panda/panda.urdf",
            [0, 0, self.table_z],
            useFixedBase=True,
            physicsClientId=self.client,
        )
        for j, q in zip(ARM_JOINTS, REST, strict=True):
            p.resetJointState(self.robot, j, q, physicsClientId=self.client)
        # the URDF's joint limits, a little inside (pybullet enforces them in the physics)
        info = [p.getJointInfo(self.robot, j, physicsClientId=self.client) for j in ARM_JOINTS]
        self.lower = np.array([i[8] for i in info]) + 0.01
        self.upper = np.array([i[9] for i in info]) - 0.01
        self.n_dof = sum(
            p.getJointInfo(self.robot, j, physicsClientId=self.client)[2] != p.JOINT_FIXED
            for j in range(p.getNumJoints(self.robot, physicsClientId=self.client))
        )
        for f in FINGERS:
            p.resetJointState(self.robot, f, 0.04, physicsClientId=self.client)
            p.changeDynamics(
                self.robot,
                f,
                lateralFriction=1.5,
                spinningFriction=0.01,
                physicsClientId=self.client,
            )
        # The Panda's fingers move together (a rack in the real hand): a gear constraint.
        gear = p.createConstraint(
            self.robot,
            FINGERS[0],
            self.robot,
            FINGERS[1],
            p.JOINT_GEAR,
            [1, 0, 0],
            [0, 0, 0],
            [0, 0, 0],
            physicsClientId=self.client,
        )
        p.changeConstraint(gear, gearRatio=-1, erp=0.1, maxForce=50, physicsClientId=self.client)
        self.objects: dict[str, int] = {}
        self.shapes: dict[str, ObjectShape] = {}
        yaw = math.atan2(self.world_from_table[1, 0], self.world_from_table[0, 0])
        for name, obj in scene.objects.items():
            shape = obj.shape_or_cube()
            c, v = self._shape(shape, COLOURS.get(obj.colour or "", (0.5, 0.5, 0.5, 1.0)))
            world = self.world_from_table @ np.array(
                [obj.xy_m[0], obj.xy_m[1], shape.height_m / 2, 1.0]
            )
            body = p.createMultiBody(
                mass_of(shape),
                c,
                v,
                world[:3].tolist(),
                p.getQuaternionFromEuler([0, 0, yaw]),
                physicsClientId=self.client,
            )
            p.changeDynamics(
                body,
                -1,
                lateralFriction=1.2,
                spinningFriction=0.01,
                rollingFriction=0.001 if shape.kind == "sphere" else 0.0,
                physicsClientId=self.client,
            )
            self.objects[name] = body
            self.shapes[name] = shape
        #: the bins (container locations), world frame
        self.bins: dict[str, BinPlace] = {}
        for name, shape in {**plan.containers, **scene.containers}.items():
            if name not in scene.locations:
                continue
            xy = scene.locations[name]
            centre = self.world_from_table @ np.array([xy[0], xy[1], 0.0, 1.0])
            half = [shape.size_m[0] / 2, shape.size_m[1] / 2, BIN_FLOOR_M / 2]
            col_bin = p.createCollisionShape(
                p.GEOM_BOX, halfExtents=half, physicsClientId=self.client
            )
            vis_bin = p.createVisualShape(
                p.GEOM_BOX, halfExtents=half, rgbaColor=BIN_RGBA, physicsClientId=self.client
            )
            tray = p.createMultiBody(
                0,
                col_bin,
                vis_bin,
                [centre[0], centre[1], self.table_z + BIN_FLOOR_M / 2],
                p.getQuaternionFromEuler([0, 0, yaw]),
                physicsClientId=self.client,
            )
            p.changeDynamics(tray, -1, lateralFriction=1.2, physicsClientId=self.client)
            self.bins[name] = BinPlace(
                (float(centre[0]), float(centre[1])), yaw, shape, floor_m=BIN_FLOOR_M
            )
        self.sim_s = 0.0
        self.settle(120)

    def _shape(self, shape: ObjectShape, rgba: tuple[float, ...]) -> tuple[int, int]:
        """The collision and visual shapes of an object (pybullet ids)."""
        p = self.p
        if shape.kind == "sphere":
            r = shape.size_m[0] / 2
            return (
                p.createCollisionShape(p.GEOM_SPHERE, radius=r, physicsClientId=self.client),
                p.createVisualShape(
                    p.GEOM_SPHERE, radius=r, rgbaColor=rgba, physicsClientId=self.client
                ),
            )
        if shape.kind in ("cylinder", "plate"):
            r, h = shape.size_m[0] / 2, shape.height_m
            return (
                p.createCollisionShape(
                    p.GEOM_CYLINDER, radius=r, height=h, physicsClientId=self.client
                ),
                p.createVisualShape(
                    p.GEOM_CYLINDER, radius=r, length=h, rgbaColor=rgba, physicsClientId=self.client
                ),
            )
        half = [e / 2 for e in shape.size_m]
        return (
            p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=self.client),
            p.createVisualShape(
                p.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=self.client
            ),
        )

    def state(self, name: str) -> BodyState:
        """Object ``name``'s centre and tilt, world frame."""
        x, y, z = (float(v) for v in self.position(name))
        return BodyState((x, y, z), self.tilt_deg(name))

    def states(self) -> dict[str, BodyState]:
        """Every object's state, by body name."""
        return {n: self.state(n) for n in self.objects}

    def close(self) -> None:
        """Disconnect from pybullet."""
        self.p.disconnect(physicsClientId=self.client)

    def settle(self, steps: int) -> None:
        """Step the physics ``steps`` times without commands."""
        for _ in range(steps):
            self.p.stepSimulation(physicsClientId=self.client)
        self.sim_s += steps * self.dt

    def joints(self) -> np.ndarray:
        """The arm's seven joint angles, shape ``(7,)``, radians."""
        return np.array(
            [
                self.p.getJointState(self.robot, j, physicsClientId=self.client)[0]
                for j in ARM_JOINTS
            ]
        )

    def ik(
        self, xyz: np.ndarray, quat: tuple[float, ...], seed: list[float], local: bool = False
    ) -> np.ndarray:
        """Joint angles for a hand pose, inside the joint limits (the state is restored).

        pybullet's null-space solver does not keep to the joint limits (it returned
        joint 2 at -2.14 rad, past the Panda's -1.83, so the arm stopped at the limit
        with the hand 2 cm off the stack it was lowering a cube onto), and from one
        waypoint to the next it may jump to another arm configuration (next to the
        base, 0.5 rad on five joints for 5 cm of hand travel: the hand swept sideways
        and knocked the cube it was descending onto). So its answer is clipped to the
        limits and refined by damped least squares on the joints free to move, until
        the tool point is within 0.1 mm and 0.1 degree.

        Args:
            xyz: the tool point, shape ``(3,)``, metres, world frame.
            quat: the hand's orientation ``(x, y, z, w)``.
            seed: joint angles to start from (and, globally, to stay near).
            local: first try damped least squares from ``seed`` alone (a continuous
                step for a Cartesian path); pybullet's solver only if that fails.
        """
        saved = self.joints()
        start = np.clip(np.asarray(seed, dtype=float), self.lower, self.upper)
        sol = None
        if local:
            q, err_m, err_rad = self._refine_ik(start, xyz, quat)
            if err_m < 5e-4 and err_rad < math.radians(0.5):
                sol = q
        if sol is None:
            self._set_arm(start)
            q = start
            for _ in range(4):
                q = np.array(
                    self.p.calculateInverseKinematics(
                        self.robot,
                        EE_LINK,
                        xyz.tolist(),
                        list(quat),
                        lowerLimits=self.lower.tolist(),
                        upperLimits=self.upper.tolist(),
                        jointRanges=(self.upper - self.lower).tolist(),
                        restPoses=list(seed),
                        maxNumIterations=200,
                        residualThreshold=1e-6,
                        physicsClientId=self.client,
                    )[:7]
                )
                q = np.clip(q, self.lower, self.upper)
                self._set_arm(q)
            sol = self._refine_ik(q, xyz, quat)[0]
        self._set_arm(saved)
        return sol

    def _set_arm(self, q: np.ndarray) -> None:
        for j, v in zip(ARM_JOINTS, q, strict=True):
            self.p.resetJointState(self.robot, j, float(v), physicsClientId=self.client)

    def _pose_error(self, xyz: np.ndarray, quat: tuple[float, ...]) -> np.ndarray:
        """Position and rotation error (6,) of the tool point at the arm's set joints."""
        state = self.p.getLinkState(
            self.robot, EE_LINK, computeForwardKinematics=True, physicsClientId=self.client
        )
        e_pos = xyz - np.array(state[4])
        now = np.array(self.p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        goal = np.array(self.p.getMatrixFromQuaternion(list(quat))).reshape(3, 3)
        r = goal @ now.T  # rotation still to go, world frame
        angle = math.acos(float(np.clip((np.trace(r) - 1) / 2, -1.0, 1.0)))
        axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
        norm = float(np.linalg.norm(axis))
        e_rot = axis / norm * angle if norm > 1e-9 else np.zeros(3)
        return np.concatenate([e_pos, e_rot])

    def _refine_ik(
        self, q: np.ndarray, xyz: np.ndarray, quat: tuple[float, ...], rounds: int = 60
    ) -> tuple[np.ndarray, float, float]:
        """Damped least squares inside the joint limits from ``q``.

        Returns:
            The best joint angles found, their position error (m) and rotation error (rad).
        """
        p = self.p
        best, best_cost, best_err = q.copy(), float("inf"), (float("inf"), float("inf"))
        for _ in range(rounds):
            self._set_arm(q)
            err = self._pose_error(xyz, quat)
            e_m, e_rad = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
            if e_m + 0.05 * e_rad < best_cost:
                best, best_cost, best_err = q.copy(), e_m + 0.05 * e_rad, (e_m, e_rad)
            if e_m < 1e-4 and e_rad < math.radians(0.1):
                break
            fingers = [
                p.getJointState(self.robot, f, physicsClientId=self.client)[0] for f in FINGERS
            ]
            lin, ang = p.calculateJacobian(
                self.robot,
                EE_LINK,
                [0.0, 0.0, 0.0],
                [*q.tolist(), *fingers],
                [0.0] * self.n_dof,
                [0.0] * self.n_dof,
                physicsClientId=self.client,
            )
            jac = np.vstack([np.asarray(lin), np.asarray(ang)])[:, :7]
            # a joint at a limit that the step would push further is held there
            free = np.ones(7, dtype=bool)
            dq = np.zeros(7)
            for _attempt in range(3):
                j_free = jac * free
                dq = j_free.T @ np.linalg.solve(j_free @ j_free.T + 1e-4 * np.eye(6), err)
                low, high = q <= self.lower + 1e-6, q >= self.upper - 1e-6
                stuck = (low & (dq < 0)) | (high & (dq > 0))
                if not (stuck & free).any():
                    break
                free &= ~stuck
            # at most 0.2 rad per round: damped steps stay on the local branch
            dq *= min(1.0, 0.2 / max(float(np.abs(dq).max()), 1e-12))
            q = np.clip(q + dq, self.lower, self.upper)
        return best, best_err[0], best_err[1]

    def drive(self, goal: np.ndarray, speed_rad_s: float = 1.5) -> None:
        """Follow a straight joint-space path to ``goal`` at a bounded joint speed."""
        self.follow([goal], speed_rad_s)

    def follow(self, path: list[np.ndarray], speed_rad_s: float = 1.5) -> None:
        """Follow joint-space waypoints from the current joints in one smooth motion.

        The whole path is timed by one cosine profile (the speed rises from and falls
        to zero once, ``speed_rad_s`` on average over the largest joint's travel): a
        stop and start at every waypoint, or a step change of speed, jerked a carried
        cube out of the fingers or turned it in them.
        """
        p = self.p
        points = [self.joints(), *(np.asarray(q, dtype=float) for q in path)]
        legs = [float(np.abs(b - a).max()) for a, b in itertools.pairwise(points)]
        total = sum(legs)
        n = max(8, int(total / (speed_rad_s * self.dt)))
        ends = np.cumsum(legs)
        for i in range(1, n + 1):
            s = total * (0.5 - 0.5 * math.cos(math.pi * i / n))
            k = min(int(np.searchsorted(ends, s)), len(legs) - 1)
            before = ends[k] - legs[k]
            u = 1.0 if legs[k] <= 0 else min(1.0, max(0.0, (s - before) / legs[k]))
            q = points[k] + (points[k + 1] - points[k]) * u
            p.setJointMotorControlArray(
                self.robot,
                ARM_JOINTS,
                p.POSITION_CONTROL,
                targetPositions=q.tolist(),
                forces=[200.0] * 7,
                physicsClientId=self.client,
            )
            p.stepSimulation(physicsClientId=self.client)
        self.settle(24)
        self.sim_s += n * self.dt

    def hand(self) -> np.ndarray:
        """The tool point's position, shape ``(3,)``, metres, world frame."""
        return np.array(self.p.getLinkState(self.robot, EE_LINK, physicsClientId=self.client)[4])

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

        Objects named in ``ignore`` (the one being grasped) do not count. The arm is
        set to ``q`` only for the check (its state is restored).
        """
        saved = self.joints()
        self._set_arm(q)
        try:
            for name, body in self.objects.items():
                if name in ignore:
                    continue
                if self.p.getClosestPoints(self.robot, body, margin_m, physicsClientId=self.client):
                    return True
            return False
        finally:
            self._set_arm(saved)

    def plan_descent(
        self,
        above: np.ndarray,
        low: np.ndarray,
        quat: tuple[float, ...],
        ignore: set[str],
    ) -> tuple[list[float], list[np.ndarray]]:
        """An arm posture above ``low`` from which the straight descent hits nothing.

        The Panda has one joint more than a pose needs: the elbow can swing about the
        shoulder-wrist line. Reaching for a cube behind a tower, the default posture's
        forearm swept through the tower's top. So postures with the elbow swung are
        tried (IK seeds) until the descent's waypoints (every 1 cm) keep 1 cm from
        every object but those in ``ignore``.

        Returns:
            The IK seed of the posture above, and the descent's joint waypoints
            (the default posture's when none is clear).
        """
        bearing = float(np.clip(math.atan2(above[1], above[0]), -2.8, 2.8))
        first: tuple[list[float], list[np.ndarray]] | None = None
        for swing in (0.0, 0.5, -0.5, 1.0, -1.0, 1.5, -1.5, 2.0, -2.0):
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
        # the hand turns with the bearing, so the wrist stays inside its limits
        yaw0 = self._hand_yaw()
        rot1 = np.array(self.p.getMatrixFromQuaternion(list(quat))).reshape(3, 3)
        yaw1 = math.atan2(rot1[1, 0], rot1[0, 0])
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

    def _hand_yaw(self) -> float:
        quat = self.p.getLinkState(self.robot, EE_LINK, physicsClientId=self.client)[5]
        rot = np.array(self.p.getMatrixFromQuaternion(quat)).reshape(3, 3)
        return math.atan2(rot[1, 0], rot[0, 0])

    def line(self, start: np.ndarray, end: np.ndarray, quat: tuple[float, ...], n: int = 8) -> bool:
        """A straight Cartesian motion (approach or retreat): IK every 1 cm or ``n`` times."""
        steps = max(n, int(np.ceil(np.linalg.norm(end - start) / 0.01)))
        path: list[np.ndarray] = []
        for u in np.linspace(0, 1, steps + 1)[1:]:
            seed = path[-1] if path else self.joints()
            path.append(self.ik(start + (end - start) * u, quat, seed.tolist(), True))
        self.follow(path, 0.5)
        return bool(np.linalg.norm(self.hand() - end) < 0.01)

    def touching(self, name: str) -> bool:
        """Whether a finger touches object ``name``."""
        return any(
            self.p.getContactPoints(
                self.robot, self.objects[name], f, -1, physicsClientId=self.client
            )
            for f in FINGERS
        )

    def tilt_deg(self, name: str) -> float:
        """How far object ``name`` is tipped from standing on its base (degrees).

        A cube stands on any face (0-45 degrees); a sphere is never tipped.
        """
        quat = self.p.getBasePositionAndOrientation(
            self.objects[name], physicsClientId=self.client
        )[1]
        rot = np.array(self.p.getMatrixFromQuaternion(quat)).reshape(3, 3)
        shape = self.shapes[name]
        if shape.kind == "sphere":
            return 0.0  # a ball stands any way up
        if shape.kind == "box" and max(shape.size_m) - min(shape.size_m) < 1e-6:
            # a cube: the axis nearest the vertical, whichever face it stands on
            up = float(np.abs(rot[2, :]).max())
        else:
            up = float(rot[2, 2])  # its own z: standing on its base
        return math.degrees(math.acos(float(np.clip(up, -1.0, 1.0))))

    def mass_kg(self, name: str) -> float:
        """The mass of object ``name`` (kg)."""
        return float(self.p.getDynamicsInfo(self.objects[name], -1, physicsClientId=self.client)[0])

    def position(self, name: str) -> np.ndarray:
        """Where object ``name`` is, shape ``(3,)``, metres, world frame."""
        return np.array(
            self.p.getBasePositionAndOrientation(self.objects[name], physicsClientId=self.client)[0]
        )

    def holding(self, name: str) -> bool:
        """Whether both fingers touch object ``name``."""
        contacts = [
            c
            for f in FINGERS
            for c in self.p.getContactPoints(
                self.robot, self.objects[name], f, -1, physicsClientId=self.client
            )
        ]
        return len({c[3] for c in contacts}) == 2

    def upright(self) -> None:
        """Drive the arm upright, out of the overhead camera's view."""
        self.drive(np.array(UPRIGHT))

    def camera(self) -> PinholeCamera:
        """The overhead camera that sees the table."""
        centre = self.world_from_table[:2, 3]
        return PinholeCamera.looking_down(
            (float(centre[0]), float(centre[1])), CAMERA_HEIGHT_M, 26.0, CAMERA_PX
        )

    def image_bgr(self, cam: PinholeCamera) -> tuple[np.ndarray, np.ndarray]:
        """A camera image and the mask of the robot's own pixels (its self-filter)."""
        p = self.p
        eye = cam.world_from_camera[:3, 3]
        view = p.computeViewMatrix(eye.tolist(), [eye[0], eye[1], self.table_z], [0, 1, 0])
        fov = math.degrees(2 * math.atan(cam.height_px / (2 * cam.fy_px)))
        proj = p.computeProjectionMatrixFOV(fov, 1.0, 0.1, 3.0)
        _, _, rgba, _, seg = p.getCameraImage(
            cam.width_px,
            cam.height_px,
            view,
            proj,
            renderer=p.ER_TINY_RENDERER,
            physicsClientId=self.client,
        )
        rgb = np.reshape(np.asarray(rgba, dtype=np.uint8), (cam.height_px, cam.width_px, 4))[
            :, :, :3
        ]
        robot = np.reshape(np.asarray(seg), (cam.height_px, cam.width_px)) == self.robot
        return np.ascontiguousarray(rgb[:, :, ::-1]), robot


def top_down(yaw: float) -> tuple[float, float, float, float]:
    """A top-down gripper orientation of ``yaw`` radians, quaternion ``(x, y, z, w)``."""
    return quaternion_xyzw(top_down_rotation(yaw))


def target_xyz(t: Target) -> np.ndarray:
    """A target's position, shape ``(3,)``, metres, world frame."""
    return np.array([t.pose.pose.position.x, t.pose.pose.position.y, t.pose.pose.position.z])


def target_quat(t: Target) -> tuple[float, float, float, float]:
    """A target's orientation, quaternion ``(x, y, z, w)``."""
    o = t.pose.pose.orientation
    return (o.x, o.y, o.z, o.w)
