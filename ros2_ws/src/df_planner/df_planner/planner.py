"""FootstepPlanner: one planning tick from the measured robot state and the commanded twist to a
df_common.types.Plan (contact schedule, body reference, footholds, swings) over the MPC horizon.

Stateful across ticks: the gait schedule and its pending change, the yaw reference, each foot's
position at lift-off (forward kinematics of the last measured state in stance), and the previous
plan's footholds (for continuity). A time that goes backwards (a simulator reset) resets it.
"""

import math

import numpy as np

from df_common.conventions import LEG_NAMES, NUM_LEGS
from df_common.gait import STAND, GaitError, make_any_gait, stand_gait
from df_common.go2_kinematics import Go2Kinematics
from df_common.rotations import quat_to_yaw_floats, wrap_angle
from df_common.terrain import TerrainMap, load_map
from df_common.types import Plan, RobotState, robot_state_problem

from df_planner.beams import BeamGeometry
from df_planner.body_reference import ReferencePath, clamp_twist, reference_rows
from df_planner.footholds import FootholdPlanner
from df_planner.gait_schedule import GaitSchedule
from df_planner.parameters import GAIT_NAMES, PlannerParameters
from df_planner.terrain_raster import TerrainRaster


class PlanningError(ValueError):
    """An input the planner refuses (non-finite state, malformed twist)."""


class FootstepPlanner:
    def __init__(self, terrain: TerrainMap, params: PlannerParameters = None, model=None):
        self.params = params if params is not None else PlannerParameters()
        if not isinstance(self.params, PlannerParameters):
            raise TypeError(f"params must be a PlannerParameters, got {type(self.params).__name__}")
        p = self.params
        self.terrain = terrain
        self.raster = TerrainRaster(terrain, p.raster_resolution, p.foot_radius, p.raster_margin)
        self.kinematics = Go2Kinematics(model)
        self.geometry = self.kinematics.standing_geometry(p.foot_radius, p.reach_fraction)
        self.beams = BeamGeometry(terrain, p.beam_approach_distance, p.beam_capture_distance)
        self.footholds = FootholdPlanner(self.raster, self.beams, self.geometry, p)
        self.requested_gait = make_any_gait(p.gait, p.duty_factor, p.swing_time)
        self.clipped_footholds = 0
        narrow = self.raster.untraversable_surfaces()
        self.map_notes = (f"no foothold fits on {', '.join(narrow)} (foot radius {p.foot_radius} m)"
                          if narrow else "")
        self.reset()

    @classmethod
    def from_map_file(cls, path, params: PlannerParameters = None, model=None) -> "FootstepPlanner":
        """Load the map with df_common.terrain.load_map (MapError names the file and the problem)."""
        return cls(load_map(path), params, model)

    # ----- commands ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the past: stand, no lift-offs, no previous footholds, yaw reference from the state."""
        self.schedule = GaitSchedule(stand_gait(self.requested_gait.swing_time), 0.0)
        self._t_last = None
        self._yaw_ref = None
        self._wz_last = 0.0
        self._last_stance_position = [None] * NUM_LEGS
        self._liftoff = [None] * NUM_LEGS          # (liftoff time, position) of the swing in progress
        self._previous = [None] * NUM_LEGS         # (touchdown time, foothold) of the last plan
        self._counted = [None] * NUM_LEGS          # touchdown time of the swing last counted as clipped

    def set_gait(self, name: str, duty_factor: float, swing_time: float) -> None:
        """Request a gait ("stand", "trot", "walk"); it takes effect at the next cycle boundary.
        Raises ValueError (GaitError) naming the allowed range when the request is invalid."""
        if name not in GAIT_NAMES:
            raise GaitError(f"unknown gait {name!r}: choose one of {list(GAIT_NAMES)}")
        self.requested_gait = make_any_gait(name, duty_factor, swing_time)

    # ----- planning ---------------------------------------------------------------------------
    def plan(self, state: RobotState, twist) -> Plan:
        """One planning tick at state.t; twist = (vx, vy, wz) in the base frame. Raises
        PlanningError (a ValueError) for a non-finite state or twist."""
        p = self.params
        _check_state(state)
        try:
            twist, clamped = clamp_twist(twist, p.max_forward_speed, p.max_lateral_speed, p.max_yaw_rate)
        except ValueError as e:
            raise PlanningError(str(e)) from e
        t = float(state.t)
        notes = []
        if self._t_last is not None and t < self._t_last - 1e-9:
            self.reset()
            notes.append("time went back: planner reset")
        if clamped:
            notes.append("twist clamped to the limits")

        sched, (vx_cmd, vy_cmd, wz_cmd) = self._schedule_gait(t, twist, notes)
        feet = self.kinematics.foot_positions(state.position, state.quaternion, state.joint_positions)
        feet_list = feet.tolist()
        self._update_yaw_reference(state, t, wz_cmd)
        path, v_error = self._body_path(state, t, feet_list, sched.current.standing, (vx_cmd, vy_cmd, wz_cmd))
        N, dt = p.horizon, p.dt
        contact = sched.contact(t, dt, N)
        (foot_positions, measured, liftoff_time, touchdown_time, liftoff_position, foothold,
         foothold_valid) = self._plan_legs(sched, t, feet, feet_list, path, v_error, notes)
        body_reference = self._body_reference(path, t, foot_positions, measured, feet_list)

        foothold_valid = np.array(foothold_valid)
        if not foothold_valid.all():
            notes.insert(0, "no valid foothold for " + ", ".join(
                LEG_NAMES[i] for i in range(NUM_LEGS) if not foothold_valid[i]))
        if self.map_notes:
            notes.append(self.map_notes)
        gait = sched.current.gait
        return Plan(
            t0=t, dt=dt, gait=gait, contact=contact, body_reference=body_reference,
            foot_positions=foot_positions, liftoff_time=np.array(liftoff_time),
            touchdown_time=np.array(touchdown_time), liftoff_position=np.array(liftoff_position),
            foothold=np.array(foothold), foothold_valid=foothold_valid,
            swing_apex_height=p.swing_apex_height, gait_phase=sched.gait_phase(t),
            clipped_footholds=self.clipped_footholds, valid=True,
            status="; ".join([_gait_label(gait)] + notes))


    # ----- the steps of plan() ------------------------------------------------------------------
    def _schedule_gait(self, t, twist, notes):
        """Gait: the requested one, or stand while the twist is idle. Returns the schedule at t and
        the commanded twist (zero when standing by request)."""
        p = self.params
        vx_cmd, vy_cmd, wz_cmd = (float(v) for v in twist)
        idle = math.hypot(vx_cmd, vy_cmd) < p.idle_speed and abs(wz_cmd) < p.idle_yaw_rate
        wanted = self.requested_gait
        if wanted.name != STAND and p.stand_when_idle and idle:
            wanted = stand_gait(wanted.swing_time)
        sched = self.schedule
        sched.advance(t)
        sched.request(wanted, t)
        sched.advance(t)
        if wanted.name == STAND:
            vx_cmd = vy_cmd = wz_cmd = 0.0
        if sched.pending is not None:
            notes.append(f"{_gait_label(sched.pending.gait)} from t={sched.pending.start:.3f}")
        return sched, (vx_cmd, vy_cmd, wz_cmd)

    def _update_yaw_reference(self, state, t, wz_cmd):
        """Yaw reference integrated from the commanded yaw rate, kept within max_yaw_error of the
        measured yaw."""
        p = self.params
        yaw_meas = quat_to_yaw_floats(state.quaternion)
        if self._yaw_ref is None:
            self._yaw_ref = yaw_meas
        else:
            self._yaw_ref += self._wz_last * (t - self._t_last)
        err = min(max(wrap_angle(self._yaw_ref - yaw_meas), -p.max_yaw_error), p.max_yaw_error)
        self._yaw_ref = yaw_meas + err
        self._wz_last = wz_cmd
        self._t_last = t

    def _body_path(self, state, t, feet_list, standing, command):
        """Body path: from the measured base, or over the feet when standing; and the measured
        horizontal velocity's error against it now."""
        if standing:
            c, s = math.cos(self._yaw_ref), math.sin(self._yaw_ref)
            ox, oy = self.geometry.stance_centre_offset
            mx = sum(f[0] for f in feet_list) / NUM_LEGS
            my = sum(f[1] for f in feet_list) / NUM_LEGS
            path = ReferencePath(t, (mx - (c * ox - s * oy), my - (s * ox + c * oy)), self._yaw_ref,
                                 (0.0, 0.0, 0.0), self.beams)
        else:
            path = ReferencePath(t, state.position[:2], self._yaw_ref, command, self.beams)
        _, y_now, _, vx_now, vy_now = path.sample_at(t)
        # measured minus reference now: world vx, vy, and the lateral position (the reference starts
        # at the measured base, so y_now differs from it only where a beam pulls it to the axis)
        v_error = (float(state.linear_velocity[0]) - vx_now, float(state.linear_velocity[1]) - vy_now,
                   float(state.position[1]) - y_now)
        return path, v_error

    def _plan_legs(self, sched, t, feet, feet_list, path, v_error, notes):
        """Contact schedule, swings and footholds of every leg over the horizon: (foot_positions,
        measured, liftoff_time, touchdown_time, liftoff_position, foothold, foothold_valid)."""
        p = self.params
        N, dt = p.horizon, p.dt
        t_end = t + N * dt
        foot_positions = np.repeat(feet[None, :, :], N, axis=0)
        measured = np.ones((N, NUM_LEGS), dtype=bool)     # steps at the measured foot position
        liftoff_time = [math.inf] * NUM_LEGS
        touchdown_time = [math.inf] * NUM_LEGS
        liftoff_position = [list(f) for f in feet_list]
        foothold = [list(f) for f in feet_list]
        foothold_valid = [True] * NUM_LEGS
        for leg in range(NUM_LEGS):
            swings = sched.swings(leg, t, t_end)
            if not swings or swings[0].liftoff > t:       # in stance now
                self._last_stance_position[leg] = feet_list[leg]
                self._liftoff[leg] = None
                lift_pos = feet_list[leg]
            else:                                          # in swing: where did it lift off?
                rec = self._liftoff[leg]
                if rec is None or abs(rec[0] - swings[0].liftoff) > 1e-9:
                    start = self._last_stance_position[leg]
                    rec = (swings[0].liftoff, start if start is not None else feet_list[leg])
                    self._liftoff[leg] = rec
                lift_pos = rec[1]
            if not swings:
                continue
            first = swings[0]
            prev = self._previous[leg]
            prefer = prev[1] if prev is not None and abs(prev[0] - first.touchdown) < 1e-9 else None
            start = lift_pos
            for i, sw in enumerate(swings):
                target = self.footholds.target(leg, path, sw.touchdown, sw.stance_after, v_error)
                fh = self.footholds.place(target, prefer if i == 0 else None, start)
                if i == 0:
                    liftoff_time[leg], touchdown_time[leg] = sw.liftoff, sw.touchdown
                    liftoff_position[leg] = lift_pos
                    foothold[leg] = fh.position
                    foothold_valid[leg] = fh.valid
                    self._previous[leg] = (sw.touchdown, fh.position)
                    if fh.clipped and self._counted[leg] != sw.touchdown:
                        self._counted[leg] = sw.touchdown
                        self.clipped_footholds += 1
                    if fh.note:
                        notes.append(f"{LEG_NAMES[leg]}: {fh.note}")
                k0 = max(math.ceil((sw.liftoff - t) / dt - 0.5 - 1e-9), 0)   # first step with mid >= lift-off
                foot_positions[k0:, leg] = fh.position
                measured[k0:, leg] = False
                start = fh.position
        return foot_positions, measured, liftoff_time, touchdown_time, liftoff_position, foothold, foothold_valid

    def _body_reference(self, path, t, foot_positions, measured, feet_list):
        """Height: standing height above the mean surface under the feet at each step (the map's
        surface under a measured foot, so a foot lifted by a push does not raise it); the body
        reference rows of the path at t0 + (k+1) dt."""
        p = self.params
        N, dt = p.horizon, p.dt
        mids = t + (np.arange(N) + 0.5) * dt
        surface = foot_positions[:, :, 2] - p.foot_radius
        for leg in range(NUM_LEGS):
            top = self.raster.surface_height_at(feet_list[leg][0], feet_list[leg][1])
            if top is not None:
                surface[measured[:, leg], leg] = top
        z = surface.mean(axis=1) + self.geometry.standing_height + p.body_height_offset
        times = mids + 0.5 * dt
        z_rows = np.empty(N)
        z_rows[:-1] = 0.5 * (z[:-1] + z[1:])
        z_rows[-1] = z[-1]
        return reference_rows(path, times, z_rows)


def _gait_label(g) -> str:
    return STAND if g.name == STAND else f"{g.name} d={g.duty_factor:.2f} T={g.period:.3f} s"


def _check_state(state: RobotState) -> None:
    problem = robot_state_problem(state)
    if problem:
        raise PlanningError(f"{problem}: no plan from it")
