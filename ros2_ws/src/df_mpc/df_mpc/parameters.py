"""Tunables of the MPC and of its node, with the ranges they are validated against.

Defaults are mirrored in config/df_mpc.yaml (key `mpc_node`); docs/mpc.md says where each came from.
"""

from dataclasses import dataclass

from df_common.conventions import BODY_STATE_FIELDS
from df_common.validation import check_bool, check_integer, check_number
from df_mpc.centroidal_model import INERTIA_MODELS

# BODY_STATE_FIELDS order (roll pitch yaw x y z wx wy wz vx vy vz): docs/conventions.md's prototype weights with
# roll 3.27 and y 72.3 from the push tuning (df_push_tuning tune, docs/results/README.md; were 0.25 and 20).
# wx and wy were not named there; 0.01 was chosen by the closed-loop measurement in docs/mpc.md.
DEFAULT_STATE_WEIGHTS = (3.27, 0.25, 10.0, 2.0, 72.3, 50.0, 0.01, 0.01, 0.3, 0.2, 2.0, 0.1)


@dataclass
class MpcParameters:
    """What the convex centroidal MPC is built from. Validated on construction."""
    horizon: int = 15                 # N steps
    dt: float = 0.02                  # step [s]; the plan's dt must equal it
    state_weights: tuple = DEFAULT_STATE_WEIGHTS  # 12 weights on BODY_STATE_FIELDS errors
    force_weight: float = 1e-6        # effort weight per N^2
    mu: float = 0.6                   # friction coefficient of the pyramid
    f_min: float = 1.0                # normal force bounds of a stance foot [N] (docs/mpc.md: was 10.4)
    f_max: float = 200.0
    max_solve_ms: float = 5.0         # OSQP time limit per solve (wall clock); over it: fallback
    osqp_eps_abs: float = 1e-4        # OSQP tolerances, in the scaled QP (forces / (m g)); chosen
    osqp_eps_rel: float = 1e-4        # by the measurement in docs/mpc.md
    osqp_max_iter: int = 4000
    osqp_check_termination: int = 5   # iterations between OSQP's convergence checks
    osqp_scaling: int = 3             # OSQP's Ruiz equilibration passes (redone on every update)
    osqp_polishing: bool = False      # OSQP's active-set polishing step
    accept_inaccurate: bool = True    # use OSQP's "solved inaccurate" results (see docs/mpc.md)
    disturbance_observer: bool = True     # plan against the estimated external wrench (df_mpc.disturbance)
    disturbance_time_constant: float = 0.1    # [s] the momentum observer's low-pass (docs/mpc.md)
    disturbance_max_force: float = 60.0       # [N] estimate clamped to this
    disturbance_max_torque: float = 10.0      # [N m]
    # How long after the stamp of the state a solve starts from its forces act on the robot (as the
    # measured state shows them): the driver applies them latency_ticks (1 tick) after that state, and
    # the robot's state is itself about a tick old when it arrives (docs/mpc.md "The external wrench").
    force_delay: float = 0.004                # [s]
    # The body's rotational inertia (df_mpc.centroidal_model.INERTIA_MODELS, docs/mpc.md "Robot
    # numbers"): the whole robot's composite over-states the roll inertia by 5x when the feet stand,
    # and its torques then ring at about 23 Hz once forces are 8 ms or more old (the real-time case).
    inertia_model: str = "trunk_and_hips"

    def __post_init__(self):
        check_integer("horizon", self.horizon, 2, 60)
        check_number("dt", self.dt, 0.002, 0.1)
        w = self.state_weights
        if isinstance(w, (str, bytes)) or not hasattr(w, "__len__") or len(w) != len(BODY_STATE_FIELDS):
            raise ValueError(f"state_weights must be {len(BODY_STATE_FIELDS)} numbers "
                             f"({', '.join(BODY_STATE_FIELDS)}), got {w!r}")
        for name, value in zip(BODY_STATE_FIELDS, w):
            check_number(f"state_weights[{name}]", value, 0.0, 1e6)
        self.state_weights = tuple(float(v) for v in w)
        if not any(v > 0 for v in self.state_weights):
            raise ValueError("state_weights: at least one weight must be positive")
        check_number("force_weight", self.force_weight, 0.0, 1.0, lo_open=True)
        check_number("mu", self.mu, 0.0, 2.0, lo_open=True)
        check_number("f_min", self.f_min, 0.0, 1000.0)
        check_number("f_max", self.f_max, 0.0, 5000.0, lo_open=True)
        if not self.f_max > self.f_min:
            raise ValueError(f"f_max ({self.f_max}) must be greater than f_min ({self.f_min})")
        check_number("max_solve_ms", self.max_solve_ms, 0.1, 1000.0)
        check_number("osqp_eps_abs", self.osqp_eps_abs, 1e-12, 0.1)
        check_number("osqp_eps_rel", self.osqp_eps_rel, 0.0, 0.1)
        check_integer("osqp_max_iter", self.osqp_max_iter, 1, 1_000_000)
        check_integer("osqp_check_termination", self.osqp_check_termination, 1, 1000)
        check_integer("osqp_scaling", self.osqp_scaling, 0, 100)
        check_bool("osqp_polishing", self.osqp_polishing)
        check_bool("accept_inaccurate", self.accept_inaccurate)
        check_bool("disturbance_observer", self.disturbance_observer)
        check_number("disturbance_time_constant", self.disturbance_time_constant, 0.0, 10.0)
        check_number("disturbance_max_force", self.disturbance_max_force, 0.0, 1000.0)
        check_number("disturbance_max_torque", self.disturbance_max_torque, 0.0, 100.0)
        check_number("force_delay", self.force_delay, 0.0, 0.1)
        if self.inertia_model not in INERTIA_MODELS:
            raise ValueError(f"inertia_model must be one of {', '.join(INERTIA_MODELS)}, got {self.inertia_model!r}")


@dataclass
class MpcNodeParameters:
    """The node's own tunables (the MPC's are in MpcParameters). It solves on the MPC ticks of
    df_common.loop_timing: every mpc_every-th state tick (control_dt apart), from that tick's
    state, against the plan stamped with the same time (docs/interfaces.md)."""
    control_dt: float = 0.002         # [s] state tick; must equal df_sim's, df_planner's, df_driver's
    mpc_every: int = 4                # solve on every 4th state tick: 125 Hz of sim time
    match_stamps: bool = True         # sim: /robot_state and /plan of one tick (same stamp); false: newest
    max_state_age: float = 0.02       # [s] /clock minus the state's stamp (use_sim_time only)
    max_plan_age: float = 0.1         # [s] state time minus the plan's t0
    diagnostics_period: float = 1.0   # [s] wall time between /diagnostics messages
    realtime_priority: int = 0        # SCHED_FIFO priority of the process (1-99); 0: the default scheduler

    def __post_init__(self):
        check_integer("realtime_priority", self.realtime_priority, 0, 99)
        check_number("control_dt", self.control_dt, 0.0, 0.01, lo_open=True)
        check_integer("mpc_every", self.mpc_every, 1, 100)
        period = self.control_dt * self.mpc_every
        if period > 0.01 + 1e-12:
            raise ValueError(f"control_dt * mpc_every = {period:.4f} s: the MPC must run at 100 Hz or faster "
                             "(docs/conventions.md: 50 Hz grew a lateral force oscillation)")
        check_bool("match_stamps", self.match_stamps)
        check_number("max_state_age", self.max_state_age, 0.0, 1.0, lo_open=True)
        check_number("max_plan_age", self.max_plan_age, 0.0, 1.0, lo_open=True)
        check_number("diagnostics_period", self.diagnostics_period, 0.0, 60.0, lo_open=True)

    @property
    def rate_hz(self) -> float:
        return 1.0 / (self.control_dt * self.mpc_every)


def check_node_and_mpc(node: MpcNodeParameters, mpc: MpcParameters):
    """The plan may be up to max_plan_age old: the MPC reads it that much later, within its horizon."""
    limit = (mpc.horizon - 1) * mpc.dt
    if not node.max_plan_age < limit:
        raise ValueError(f"max_plan_age ({node.max_plan_age} s) must be shorter than the horizon less one step "
                         f"({limit:.3f} s)")
