"""Tunables of the footstep planner and of its node, with their allowed ranges.

The defaults are mirrored in config/df_planner.yaml (key `planner_node`). Robot numbers (hip
positions, standing height, leg lengths) are not here: they come from the Go2 URDF/SRDF through
`df_common.go2_kinematics`.
"""

import math
from dataclasses import dataclass, fields

from df_common.gait import GAIT_PRESETS, STAND, GaitError, make_any_gait
from df_common.validation import check_bool, check_field_ranges, check_integer, check_number, ranged

GAIT_NAMES = (STAND,) + tuple(sorted(GAIT_PRESETS))


@dataclass
class PlannerParameters:
    # Gait (docs/conventions.md): swing time held fixed, the duty factor sets the period T = t_swing / (1 - d).
    gait: str = "trot"                                      # "stand", "trot" or "walk"
    duty_factor: float = 0.5                                # trot [0.5, 0.75], walk [0.75, 0.9]
    swing_time: float = 0.15                                # [s]
    stand_when_idle: bool = True                            # zero commanded twist: all feet down at the next cycle
    #                                                         boundary
    idle_speed: float = ranged(0.02, 0.0, 0.2)              # [m/s] |(vx, vy)| below this (and |wz| below idle_yaw_rate)
    #                                                         is idle
    idle_yaw_rate: float = ranged(0.05, 0.0, 0.5)           # [rad/s]
    # MPC horizon the plan covers.
    horizon: int = ranged(16, 1, 200, integer=True)         # N steps
    dt: float = ranged(0.02, 0.001, 0.1)                    # [s] per step
    # Commanded twist limits (base frame), |value| clamped to these.
    max_forward_speed: float = ranged(0.6, 0.0, 2.0)        # [m/s]
    max_lateral_speed: float = ranged(0.3, 0.0, 1.0)        # [m/s]
    max_yaw_rate: float = ranged(1.0, 0.0, 4.0)             # [rad/s]
    max_yaw_error: float = ranged(0.3, 0.0, math.pi)        # [rad] the integrated yaw reference stays this close to the
    #                                                         measured yaw
    # Terrain raster.
    raster_resolution: float = ranged(0.01, 0.001, 0.01)    # [m] cell size, 1 cm or finer
    raster_margin: float = ranged(0.5, 0.1, 5.0)            # [m] raster extent beyond the map's surfaces
    foot_radius: float = ranged(0.022, 0.0, 0.1, lo_open=True)  # [m] df_sim's foot spheres; a foothold keeps this
    #                                                             clearance to every edge
    # Footholds.
    velocity_feedback_gain: float = ranged(0.18, 0.0, 1.0)  # [s] k in k (v - v_cmd); about sqrt(h / g) for the Go2
    lateral_position_gain: float = ranged(0.0, 0.0, 1.0)    # k_y in k_y (y - y_ref): footholds follow the body's
    #                                                         lateral offset from its reference (the beam's axis)
    reach_fraction: float = ranged(0.9, 0.5, 1.0)           # fraction of the thigh + calf length a stance leg may
    #                                                         extend to
    continuity_weight: float = ranged(0.5, 0.0, 1.0, hi_open=True)  # preference for the previous foothold when
    #                                                                 projecting (< 1)
    stance_width_on_beam: float = ranged(0.05, 0.0, 0.3)    # [m] narrowest beam stance: feet at +-this from the axis
    #                                                         (best on 0.15 m)
    beam_stance_margin: float = ranged(0.003, 0.0, 0.1)     # [m] a wider beam: feet as far out as it allows less this
    #                                                         (+ foot_radius)
    beam_edge_margin: float = ranged(0.0, 0.0, 0.1)         # [m] extra clearance to the beam's long edges beyond
    #                                                         foot_radius
    beam_approach_distance: float = ranged(0.3, 0.0, 2.0)   # [m] before/after a beam, stance and body blend towards its
    #                                                         axis
    beam_capture_distance: float = ranged(0.25, 0.0, 2.0)   # [m] only a body/foot this close to a beam's axis is "on
    #                                                         the beam"
    swing_apex_height: float = ranged(0.07, 0.0, 0.3)       # [m] above the higher end of the swing
    body_height_offset: float = ranged(-0.031, -0.1, 0.05)  # [m] added to the SRDF standing height of the body
    #                                                         reference

    def __post_init__(self):
        if self.gait not in GAIT_NAMES:
            raise ValueError(f"gait must be one of {GAIT_NAMES}, got {self.gait!r}")
        try:
            make_any_gait(self.gait, self.duty_factor, self.swing_time)
        except GaitError as e:
            raise ValueError(f"duty_factor/swing_time: {e}") from e
        check_bool("stand_when_idle", self.stand_when_idle)
        check_field_ranges(self)
        self.horizon = int(self.horizon)


@dataclass
class NodeParameters:
    """planner_node's own tunables (the planner's are PlannerParameters)."""
    map: str = "maps/beam_0.15.yaml"  # terrain file, as df_sim's `map` (relative: from the working directory)
    control_dt: float = 0.002          # [s] state tick (df_common.loop_timing.LoopTiming)
    mpc_every: int = 4                 # plan on every N-th state tick: 125 Hz of sim time at 2 ms
    match_stamps: bool = True          # sim: every /robot_state is an MPC tick, each planned once; false: newest only
    cmd_vel_timeout: float = 0.5       # [s] of state time: an older /cmd_vel counts as a zero twist
    diagnostics_period: float = 1.0    # [s] wall time between /diagnostics messages
    frame_id: str = "odom"
    realtime_priority: int = 0         # SCHED_FIFO priority of the process (1-99); 0: the default scheduler

    def __post_init__(self):
        check_integer("realtime_priority", self.realtime_priority, 0, 99)
        if not isinstance(self.map, str) or not self.map.strip():
            raise ValueError(f"map must be the path of a maps/*.yaml file, got {self.map!r}")
        check_number("control_dt", self.control_dt, 0.0005, 0.02)
        check_number("mpc_every", self.mpc_every, 1, 40, integer=True)
        self.mpc_every = int(self.mpc_every)
        if self.plan_rate < 50.0:
            raise ValueError(f"control_dt * mpc_every = {self.control_dt * self.mpc_every:.4f} s plans at "
                             f"{self.plan_rate:.1f} Hz: must be >= 50 Hz (docs/conventions.md)")
        check_bool("match_stamps", self.match_stamps)
        check_number("cmd_vel_timeout", self.cmd_vel_timeout, 0.0, 10.0, lo_open=True)
        check_number("diagnostics_period", self.diagnostics_period, 0.05, 60.0)
        if not isinstance(self.frame_id, str) or not self.frame_id:
            raise ValueError(f"frame_id must be a non-empty string, got {self.frame_id!r}")

    @property
    def plan_rate(self) -> float:
        """Plans per second of sim time."""
        return 1.0 / (self.control_dt * self.mpc_every)


# Parameters a running planner_node accepts (a gait change at the next cycle boundary); every
# other one is read at start-up only.
RUNTIME_PARAMETERS = ("gait", "duty_factor", "swing_time")


def parameter_defaults():
    """Every ROS parameter of planner_node with its default, in declaration order."""
    out = {}
    for cls in (NodeParameters, PlannerParameters):
        for f in fields(cls):
            out[f.name] = f.default
    return out
