"""The motions before the pull: visual servoing, the approach onto the lever, the press.

Controllers of ``examples/door_opening.dca``'s left branch (figure 2 of the paper), with
the spec's ports; like every door controller they read the robot's own sensors through
the :class:`~examples.door.world.World` device layer and keep what they estimate about
the door in the host's :class:`~examples.door.control.door_model.DoorBelief`
(``tests/door/test_door_geometry.py`` checks that none reads the door's description or
the ground truth). Registered in :data:`examples.door.controllers.ALL_TYPES`.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pinocchio as pin

from dcagen.runtime import Output
from examples.door.base import TUNING, FloatArray, VelocityCommand, WorldController, _sat
from examples.door.control.door_model import ray_plane
from examples.door.perception import (
    HandleDetection,
    depth_from_width,
    detect_handle,
    lever_length,
    spindle_end,
)
from models.params import BASE, GRIPPER, LASER


class VisualServoing(WorldController):
    """Image-based visual servoing on the handle, wrist camera, eye in hand.

    Drives the camera forward along its optical axis while steering so that the
    handle's centroid lands where a point straight ahead of the TCP would appear (the
    camera-to-TCP transform is calibration). The handle's depth: the camera ray through
    the blob meets the door plane the laser sees (less a typical standoff); without a
    door in the laser's fan, the lever's apparent length and a typical lever's length.
    Without a detection it commands no motion, and fails after ``vs_lost_timeout``."""

    Vel = Output()
    period = TUNING.vs_period

    def init(self) -> None:
        kin = self.world.kin
        q0 = self.world.q()
        cam, tcp = kin.fk(q0, "wrist_cam"), kin.fk(q0, "tcp")
        self.tcp_in_cam = cam.inverse() * tcp  # constant: both frames ride on joint 6
        self.k = self.world.camera_matrix("wrist_cam")

    def run(self) -> None:
        self.last_seen = self.now()
        self.detections = 0
        self.Vel.write(VelocityCommand())

    def target_pixel(self, depth: float) -> tuple[float, float]:
        """Pixel where the point ``depth`` ahead of the TCP's origin (camera depth) appears."""
        z_tool = self.tcp_in_cam.rotation[:, 2]
        p0 = self.tcp_in_cam.translation
        # The point on the TCP's approach axis at camera depth ``depth``.
        s = (depth + p0[2]) / max(-z_tool[2], 1e-6)
        p = p0 + s * z_tool
        f, cx, cy = self.k[0, 0], self.k[0, 2], self.k[1, 2]
        return f * p[0] / -p[2] + cx, -f * p[1] / -p[2] + cy

    def calc(self) -> None:
        det = detect_handle(self.world.render("wrist_cam"))
        if det is None:
            self.Vel.write(VelocityCommand())
            if self.now() - self.last_seen > self.tuning.vs_lost_timeout:
                self.fail("visual servoing: the handle is not in the camera's view")
            return
        self.last_seen = self.now()
        self.detections += 1
        f = self.k[0, 0]
        depth = float(np.clip(self.depth(det), 0.15, 3.0))
        tu, tv = self.target_pixel(depth)
        eu, ev = det.u - tu, det.v - tv
        g = self.tuning.vs_gain
        v_cam = np.array([g * eu * depth / f, -g * ev * depth / f, -self.tuning.vs_speed])
        r_cam = self.world.tool_pose("wrist_cam").rotation
        self.Vel.write(VelocityCommand(np.concatenate((r_cam @ v_cam, np.zeros(3)))))

    def depth(self, det: HandleDetection) -> float:
        """Camera depth (m) of the handle: ray through the blob to the laser's door plane."""
        w = self.world
        plane = door_plane_from_laser(w.laser(), w.base_pose())
        if plane is not None:
            cam = w.tool_pose("wrist_cam")
            centre, n2 = plane
            n = np.array([n2[0], n2[1], 0.0])
            face = np.array([centre[0], centre[1], cam.translation[2]])
            ray = cam.rotation @ camera_ray(det.u, det.v, self.k)
            hit = ray_plane(cam.translation, ray, face - self.tuning.standoff_guess * n, n)
            if hit is not None:
                return float(-(cam.rotation.T @ (hit - cam.translation))[2])
        return depth_from_width(det, self.k[0, 0], self.tuning.lever_length_guess)

    def stop(self) -> None:
        self.Vel.write(VelocityCommand())


def _norm3(v: FloatArray) -> float:
    """|v| of a 3-vector in plain floats (``np.linalg.norm``: ~3 us at the control rate)."""
    x, y, z = v.tolist()
    return math.hypot(x, y, z)


def _cross3(a: FloatArray, b: FloatArray) -> FloatArray:
    """``np.cross`` of two 3-vectors in plain floats (``np.cross``: ~50 us a call)."""
    ax, ay, az = a.tolist()
    bx, by, bz = b.tolist()
    return np.array([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])


def camera_ray(u: float, v: float, k: FloatArray) -> FloatArray:
    """Direction (camera frame, MuJoCo convention: looking along -z) through pixel (u, v)."""
    return np.array([(u - k[0, 2]) / k[0, 0], -(v - k[1, 2]) / k[1, 1], -1.0])


def door_plane_from_laser(ranges: FloatArray, base_pose: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """(point on the door face, unit normal into the door), world xy, from the laser fan.

    A line fitted through the beams' hit points; ``None`` with fewer than 3 hits."""
    x, y, yaw = base_pose
    c, s = np.cos(yaw), np.sin(yaw)
    pts = []
    for r, a in zip(ranges, LASER.angles, strict=True):
        if r > 0:
            pb = np.array([BASE.half_size[0] + 0.005 + r * np.cos(a), r * np.sin(a)])
            pts.append(np.array([x + c * pb[0] - s * pb[1], y + s * pb[0] + c * pb[1]]))
    if len(pts) < 3:
        return None
    p = np.array(pts)
    centre = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - centre)
    normal = vt[-1]
    forward = np.array([c, s])
    if normal @ forward < 0:
        normal = -normal
    return centre, normal / np.linalg.norm(normal)


class LinearTrajectory(WorldController):
    """Straight-line approach onto the lever, gripper aligned with the door.

    At its start it holds still for ``scans`` laser periods and locates the lever: the
    door plane from the mean laser fan, the lever's pixel from the wrist camera, their
    intersection (the lever axis assumed ``standoff_guess`` in front of the face: the
    approach's overshoot covers the range of real standoffs, and the contact ends it).
    From the same image it estimates what the press and the pull need and writes it to
    the host's :class:`DoorBelief`: the lever's spindle end (:func:`spindle_end`), so the
    hinge side (the lever points from the spindle towards the hinge), the camera ray
    through the spindle, and the lever's length. Visual servoing ends close to the
    lever, so the lever may run out of the image: then (or when its ends look alike, or
    no lever-shaped blob is left in view) the tool backs off ``backoff`` along the door
    normal, facing the door, and looks again, at most ``locate_tries`` times. Then it
    moves the TCP through a pre-grasp point onto the lever (a little beyond it, so the
    palm touches and the hit detector ends it); it ends by itself if it gets there
    without touching. It fails when it cannot locate the
    door or the handle, cannot see the lever's spindle end, or the lever it sees is not
    of a lever's length (``lever_length_range``)."""

    Vel = Output()
    period = 0.01
    #: Laser scans averaged (one per period, the robot holding still) before locating:
    #: the scanner's white noise (about 1 cm) averages down by the square root.
    scans = 10

    def run(self) -> None:
        self.ranges: list[FloatArray] = []
        self.waypoints: list[tuple[FloatArray, float]] = []
        self.tries = 0
        self.looking = False  #: the waypoint is a place to look from, not the lever
        self.Vel.write(VelocityCommand())

    def look_again(self, n: FloatArray) -> bool:
        """Back off along the door normal to see the whole lever; False when out of tries."""
        self.tries += 1
        if self.tries > self.tuning.locate_tries:
            return False
        up = np.array([0.0, 0.0, 1.0])
        self.r_goal = np.column_stack([np.cross(up, n), up, n])
        back = self.world.tool_pose().translation - self.tuning.backoff * n
        self.waypoints = [(back, self.tuning.approach_speed)]
        self.looking = True
        return True

    def locate(self) -> None:
        w = self.world
        stack = np.array(self.ranges)
        hits = (stack > 0).all(axis=0)
        mean = np.where(hits, stack.mean(axis=0), -1.0)
        plane = door_plane_from_laser(mean, w.base_pose())
        image = w.render("wrist_cam")
        det = detect_handle(image)
        if plane is None:
            self.fail("approach: cannot locate the door (the laser sees no door)")
            return
        centre, n2 = plane
        n = np.array([n2[0], n2[1], 0.0])
        if det is None:  # too close to see it whole (no longer a lever's shape): back off
            if not self.look_again(n):
                self.fail("approach: cannot locate the handle (the camera sees no handle)")
            return
        end = spindle_end(image, det)
        cut = det.u_min == 0 or det.u_max == det.width - 1
        if end == 0 or cut:
            if not self.look_again(n):
                self.fail("approach: cannot see the lever's spindle end")
            return
        cam = w.tool_pose("wrist_cam")
        k = w.camera_matrix("wrist_cam")
        face = np.array([centre[0], centre[1], cam.translation[2]])
        lever_plane = face - self.tuning.standoff_guess * n
        lever = ray_plane(cam.translation, cam.rotation @ camera_ray(det.u, det.v, k), lever_plane, n)
        if lever is None:
            self.fail("approach: the camera ray through the handle misses the door")
            return
        # The spindle's pixel: half a blob height in from the spindle end (the lever's
        # rounded end); the lever points from there towards the hinge.
        half = 0.5 * (det.v_max - det.v_min + 1)
        u_spindle = det.u_max + 0.5 - half if end > 0 else det.u_min - 0.5 + half
        spindle_dir = cam.rotation @ camera_ray(u_spindle, det.v, k)
        image_x = cam.rotation[:, 0] * (-end)  # image direction spindle -> tip, in the world
        along = image_x - (image_x @ n) * n
        along[2] = 0.0
        depth = float(-(cam.rotation.T @ (lever - cam.translation))[2])
        length = lever_length(det, k[0, 0], depth)
        lo, hi = self.tuning.lever_length_range
        if not lo <= length <= hi:  # a part of the lever, or not a lever: look again
            if not self.look_again(n):
                self.fail(f"approach: the lever seen is {length:.3f} m long, not a door lever")
            return
        b = self.belief
        b.face_point, b.normal = face, n
        b.lever = lever
        b.spindle_ray = (cam.translation.copy(), spindle_dir / np.linalg.norm(spindle_dir))
        b.hinge_dir = along / np.linalg.norm(along)
        b.lever_length = length
        b.standoff = None  # measured at the grasp
        up = np.array([0.0, 0.0, 1.0])
        self.r_goal = np.column_stack([np.cross(up, n), up, n])
        self.lever = lever
        self.waypoints = [
            (lever - self.tuning.pregrasp * n, self.tuning.approach_speed),
            (lever + self.tuning.overshoot * n, self.tuning.approach_final_speed),
        ]

    def calc(self) -> None:
        if not self.waypoints:
            self.ranges.append(np.asarray(self.world.laser(), dtype=float))
            if len(self.ranges) >= self.scans:
                self.locate()
            self.Vel.write(VelocityCommand())
            return
        tool = self.world.tool_pose()
        goal, speed = self.waypoints[0]
        e_p = goal - tool.translation
        e_r = pin.log3(self.r_goal @ tool.rotation.T)
        lin = _sat(3.0 * e_p, speed)
        ang = _sat(3.0 * e_r, 0.4)
        if _norm3(e_p) < 0.004 and _norm3(e_r) < 0.02:
            self.waypoints.pop(0)
            if self.looking:  # there: hold still, scan and locate again
                self.looking = False
                self.ranges = []
                self.Vel.write(VelocityCommand())
                return
            if not self.waypoints:
                self.Vel.write(VelocityCommand())
                self.done()
                return
        self.Vel.write(VelocityCommand(np.concatenate((lin, ang))))

    def stop(self) -> None:
        self.Vel.write(VelocityCommand())


class PressHandle(WorldController):
    """Turns the grasped lever about its spindle until it meets its stop, then ends.

    The stop is felt, not assumed (:meth:`at_stop`: past ``press_release``, the wrist
    force rises or the turn stalls); the turn slows from 0.1 rad before ``press_angle``
    (where the stop of a lever held without slip is) and goes on to at most
    ``press_max``, so a lever that slips in the fingers is still pressed home.

    The spindle axis is tool z (the approach aligned the tool with the door normal)
    through the point where the camera ray through the lever's spindle end (the host's
    :class:`DoorBelief`) crosses the grasp's plane; the turn's sense is the one that
    takes the grasp point down (it depends on the hinge side). At its start it also
    measures the lever's standoff from the door: the palm touches the lever, so its axis
    is a lever radius beyond the palm face. Closed loop on the tool's measured rotation
    about the spindle axis since the start. Fails without a located spindle."""

    Vel = Output()
    period = 0.01

    def run(self) -> None:
        tool = self.world.tool_pose()
        self.r0 = tool.rotation.copy()
        self.p0 = tool.translation.copy()
        self.t0 = self.now()
        b = self.belief
        spindle = b.spindle_near(self.p0) if b.complete else None
        if spindle is None:
            self.fail("press handle: the lever's spindle was not located")
            return
        self.spindle = spindle
        self.recent: deque[tuple[float, float, float]] = deque(maxlen=6)  # (t, turn, |F|), 50 ms
        self.last_rate = self.tuning.press_rate
        # The grasp point goes down when the tool turns by sense * angle about tool z.
        down = float(_cross3(self.r0[:, 2], self.p0 - spindle)[2])
        self.sense = -1.0 if down > 0 else 1.0
        palm_to_tcp = GRIPPER.tcp_z - 2.0 * GRIPPER.palm_half_size[2]
        lever_axis = self.p0 - (palm_to_tcp - self.tuning.lever_radius_guess) * self.r0[:, 2]
        b.standoff = b.depth_of(lever_axis)

    def turned(self, r: FloatArray) -> float:
        rel = self.r0.T @ r
        return self.sense * float(np.arctan2(rel[1, 0], rel[0, 0]))

    def at_stop(self, angle: float, commanded: float) -> bool:
        """The lever has met its stop: past ``press_release``, the wrist force high or the
        turn stalled (over the last 50 ms, see :class:`Tuning`)."""
        t = self.tuning
        self.recent.append((self.now(), angle, _norm3(self.world.wrench()[:3])))
        if angle < t.press_release or len(self.recent) < (self.recent.maxlen or 0):
            return False
        t0, a0, _ = self.recent[0]
        rate = (angle - a0) / max(self.now() - t0, 1e-6)
        force = sum(f for _, _, f in self.recent) / len(self.recent)
        return force > t.press_stop_force or rate < t.press_stall * commanded

    def calc(self) -> None:
        r = self.world.tool_pose().rotation
        angle = self.turned(r)
        t = self.tuning
        slow = angle >= t.press_angle - 0.1
        commanded = t.press_slow_rate if slow else t.press_rate
        if angle >= t.press_max or self.at_stop(angle, self.last_rate):
            self.Vel.write(VelocityCommand())
            self.done(round(angle, 4))
            return
        if self.now() - self.t0 > 4.0 * t.press_angle / t.press_rate:
            self.fail(f"press handle: turned only {angle:.2f} of {t.press_angle:.2f} rad")
            return
        rate = min(commanded, 3.0 * (t.press_max + 0.03 - angle))
        self.last_rate = rate
        axis = self.sense * self.r0[:, 2]
        omega = rate * axis
        # Stay on the circle about the spindle: feed-forward plus a correction toward the
        # point the measured turn puts the TCP at.
        p = self.world.tool_pose().translation
        p_des = self.spindle + pin.exp3(angle * axis) @ (self.p0 - self.spindle)
        lin = _cross3(omega, p - self.spindle) + 4.0 * (p_des - p)
        self.Vel.write(VelocityCommand(np.concatenate((lin, omega))))

    def stop(self) -> None:
        self.Vel.write(VelocityCommand())
