"""Tunables of the leg controller and of its node. Defaults are mirrored in config/df_driver.yaml
(key `driver_node`); every value is validated with a ValueError naming the parameter and the range.

Robot numbers (limits, masses, standing pose, link lengths) are not here: they come from the URDF
and SRDF through Pinocchio. Joint gains given as [hip, thigh, calf] apply to all four legs.
"""

import math
from dataclasses import dataclass, field, fields

from df_common.validation import check_bool, check_field_ranges, check_integer, check_number, ranged


START_MODES = ("passive", "damping", "stand_up", "sit_down")
STALE_FALLBACKS = ("stand", "damping")
LINKS = ("go2",)            # the Go2 protocol (df_go2): the real robot and df_sim as a Go2


def _triple(values):
    return field(default_factory=lambda: list(values))


@dataclass
class DriverParameters:
    """Everything LegController needs besides the Go2 model."""

    # --- modes ---------------------------------------------------------------------------------
    start_mode: str = "stand_up"                            # mode entered at the first state
    auto_walk: bool = True                                  # after stand-up completes, walk once plan and forces are
    #                                                         fresh
    damping_kd: float = ranged(2.0, 0.0, 50.0, lo_open=True)  # [N m s/rad] the safe stop: kp 0, this kd on every joint
    stand_kp: list = _triple((60.0, 60.0, 60.0))            # [N m/rad] hip, thigh, calf: standing PD
    stand_kd: list = _triple((3.0, 3.0, 3.0))               # [N m s/rad]
    stand_weight_feedforward: bool = True                   # add -J^T f for the body weight shared over the feet
    stand_up_duration: float = ranged(1.5, 0.1, 10.0)       # [s] ramp from the entry pose to the SRDF standing pose
    sit_down_duration: float = ranged(1.5, 0.1, 10.0)       # [s] ramp from the entry pose to the lying pose
    stand_transition_duration: float = ranged(0.5, 0.05, 10.0)  # [s] ramp back to the standing pose when walking stops
    ramp_initial_gain_fraction: float = ranged(0.6, 0.0, 1.0)  # gains (and weight feed-forward) at the start of stand-
    #                                                            up
    ramp_gain_fraction_of_duration: float = ranged(0.5, 0.0, 1.0, lo_open=True)  # the gain ramp reaches full gains at
    #                                                                              this fraction
    lying_thigh: float = ranged(1.1, -math.pi, 2 * math.pi)  # [rad] lying pose (hips stay at the standing pose's angle)
    lying_calf: float = ranged(-2.7, -math.pi, math.pi)     # [rad]

    # --- freshness of the upstream inputs (sim time) --------------------------------------------
    plan_max_age: float = ranged(0.1, 0.0, 10.0, lo_open=True)  # [s] older plans are stale
    forces_max_age: float = ranged(0.05, 0.0, 10.0, lo_open=True)  # [s] older MPC solutions are stale
    future_tolerance: float = ranged(0.01, 0.0, 1.0)        # [s] inputs stamped further in the future are rejected
    stale_fallback: str = "stand"                           # what walking becomes on stale or invalid inputs
    fault_stand_time: float = ranged(1.0, 0.0, 10.0)        # [s] a state-source fault (estimator at ERROR): stand this
    #                                                         long, then damp

    # --- stance legs: tau = -J^T f + h_leg + low-gain PD holding the current configuration ------
    stance_kp: list = _triple((3.0, 3.0, 3.0))              # [N m/rad]
    stance_kd: list = _triple((0.5, 0.5, 0.5))              # [N m s/rad]
    stance_nonlinear_effects: bool = True                   # add the legs' gravity and Coriolis torques
    #                                                         (docs/conventions.md)

    # --- swing legs: IK targets, joint PD equivalent to a Cartesian PD, inverse-dynamics feed-forward
    swing_cartesian_kp: float = ranged(1500.0, 0.0, 20000.0)  # [N/m] joint gains = diag(J^T K J) at the measured pose
    swing_cartesian_kd: float = ranged(30.0, 0.0, 500.0)    # [N s/m]
    swing_joint_kp_max: float = ranged(250.0, 0.0, 1000.0)  # [N m/rad] cap on the derived joint gains
    swing_joint_kd_max: float = ranged(6.0, 0.0, 50.0)      # [N m s/rad]
    swing_inertial_feedforward: bool = True                 # add M_leg qdd_des (qdd from the swing curve)
    early_touchdown_phase: float = ranged(0.5, 0.0, 1.0)    # contact after this fraction of the swing ends it early
    late_touchdown_rate: float = ranged(0.3, 0.0, 5.0)      # [m/s] how fast a late foot keeps reaching down
    late_touchdown_max_depth: float = ranged(0.06, 0.0, 0.3)  # [m] below the foothold; then the leg is taken as stance
    use_foot_contacts: bool = True                          # false: stance/swing from the schedule alone
    touchdown_contact_ticks: int = 3                        # a touchdown needs the contact flag in this many
    #                                                         consecutive states (one flickering flag is no landing)
    velocity_damping: float = ranged(0.005, 0.0, 0.2)       # [m] damping of the 3x3 velocity solves near singularity

    def __post_init__(self):
        self.validate()

    def validate(self):
        if self.start_mode not in START_MODES:
            raise ValueError(f"start_mode must be one of {START_MODES}, got {self.start_mode!r}")
        if self.stale_fallback not in STALE_FALLBACKS:
            raise ValueError(f"stale_fallback must be one of {STALE_FALLBACKS}, got {self.stale_fallback!r}")
        check_integer("touchdown_contact_ticks", self.touchdown_contact_ticks, 1, 50)
        for name in ("auto_walk", "stand_weight_feedforward", "stance_nonlinear_effects",
                     "swing_inertial_feedforward", "use_foot_contacts"):
            check_bool(name, getattr(self, name))
        for name in ("stand_kp", "stand_kd", "stance_kp", "stance_kd"):
            v = getattr(self, name)
            if not isinstance(v, (list, tuple)) or len(v) != 3:
                raise ValueError(f"{name} must be a list [hip, thigh, calf] of 3 numbers, got {v!r}")
            for x in v:
                check_number(name, x, 0.0, 500.0)
            setattr(self, name, [float(x) for x in v])
        for name in check_field_ranges(self):
            setattr(self, name, float(getattr(self, name)))

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass
class DriverNodeParameters:
    """The node's own wiring parameters (not used by the core)."""
    link: str = "go2"                  # the driver owns the Go2 link (rt/lowstate in, rt/lowcmd out, go2.*), with
    #                                    the robot and with df_sim as a Go2; the only link (see LINKS)
    realtime_priority: int = 0         # SCHED_FIFO priority (1-99) of the Go2 link's thread, the rest of the
                                       # process 5 below it; 0: the default scheduler
    odom_max_age: float = 0.05         # [s] older /mocap/odom (motion capture) counts as missing
    synchronous: bool = False          # lockstep with df_sim's Go2 (trials): on the LowStates' clock, each state
    #                                    answered with the plan and forces the loop-timing rule names, waiting
    #                                    for them; false (the robot): the newest ones
    control_dt: float = 0.002          # [s] state tick (df_common.loop_timing.LoopTiming)
    mpc_every: int = 4                 # MPC ticks every N state ticks
    latency_ticks: int = 1             # plan and forces are applied this many ticks after their state
    sync_wait_timeout: float = 0.5     # [s] wall: a longer wait for the named plan and forces is reported (it goes on)
    diagnostics_period: float = 1.0    # [s] wall time between periodic /diagnostics
    start_subscribers: int = 0         # link go2 in lockstep: the first state is answered once /joint_states,
    #                                    /foot_contacts and /leg_command have this many subscribers (the recorder)

    def __post_init__(self):
        if self.link not in LINKS:
            raise ValueError(f"link must be one of {LINKS}, got {self.link!r}: the ROS-topic link is gone; df_sim is a "
                             "Go2 on the same link (interface unitree_dds; synchronous true for lockstep)")
        check_integer("realtime_priority", self.realtime_priority, 0, 99)
        check_integer("start_subscribers", self.start_subscribers, 0, 100)
        check_bool("synchronous", self.synchronous)
        check_number("odom_max_age", self.odom_max_age, 0.0, 1.0, lo_open=True)
        check_number("control_dt", self.control_dt, 0.0005, 0.02)
        for name, lo, hi in (("mpc_every", 1, 100), ("latency_ticks", 0, 100)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {v!r}")
        check_number("sync_wait_timeout", self.sync_wait_timeout, 0.0, 10.0, lo_open=True)
        check_number("diagnostics_period", self.diagnostics_period, 0.0, 60.0, lo_open=True)
        for name in ("odom_max_age", "control_dt", "sync_wait_timeout", "diagnostics_period"):
            setattr(self, name, float(getattr(self, name)))

