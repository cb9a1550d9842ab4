"""df_sim's tunables: `SimParameters` for the ROS-free simulation core and `SimNodeParameters` for
the node around it. Defaults are mirrored in config/df_sim.yaml (key `sim_node`); every field is a
ROS parameter of the same name. Robot numbers (masses, inertias, limits, standing pose) are not
here: they come from the URDF and SRDF."""

import math
from dataclasses import dataclass, field, fields

from df_common.validation import check_bool, check_integer, check_number
from df_go2.dds import DdsParameters

INTEGRATORS = ("euler", "implicitfast", "implicit", "rk4")


@dataclass(frozen=True)
class VariationParameters:
    """What differs from one real trial to the next, drawn per trial from the trial seed (df_sim.variation).
    Levels and their sources: docs/sim.md "Trial variation". enabled false: none of it (a deterministic
    trial, every seed the same)."""
    enabled: bool = True
    # Start pose, uniform in +-: where a person puts the robot down.
    start_lateral: float = 0.02             # [m] across the beam
    start_yaw: float = 0.0524               # [rad] (3 deg)
    # IMU: white noise (standard deviation per sample) and a bias constant over the trial (drawn with
    # this standard deviation), body frame.
    gyro_noise: float = 0.004               # [rad/s]
    gyro_bias: float = 0.005                # [rad/s]
    accel_noise: float = 0.03               # [m/s^2]
    accel_bias: float = 0.1                 # [m/s^2]
    # Joint encoders: white noise per sample, and a calibration offset per joint constant over the trial.
    joint_position_noise: float = 0.0005    # [rad]
    joint_position_bias: float = 0.003      # [rad]
    joint_velocity_noise: float = 0.1       # [rad/s]
    # Foot force sensors: white noise, and a gain error per foot (1 + N(0, this)) over the trial; the
    # contact flag is the noisy vertical force against sensor_contact_threshold (as the driver reads
    # a Go2's foot sensor: go2.contact_force_threshold; far above the noise, unlike the sim's own
    # 1 N contact_force_threshold, which the noise alone would exceed in every state), flipped with
    # contact_flicker's probability per state.
    foot_force_noise: float = 5.0           # [N]
    foot_force_gain: float = 0.1            # [-]
    sensor_contact_threshold: float = 20.0  # [N]
    contact_flicker: float = 0.01           # [-] per published state
    # State latency: each trial's latency is drawn uniformly in [min, max] control ticks (added to
    # latency_ticks).
    latency_min_ticks: int = 0
    latency_max_ticks: int = 2
    # Contact friction of every geom, uniform in [min, max].
    friction_min: float = 0.5
    friction_max: float = 1.25
    # Payload on the trunk: mass uniform in [min, max] (negative: the trunk lighter than the URDF says),
    # at a centre of mass offset uniform in +- these from the trunk's URDF centre of mass.
    payload_mass_min: float = -1.0          # [kg]
    payload_mass_max: float = 1.0           # [kg]
    payload_com_x: float = 0.02             # [m]
    payload_com_y: float = 0.02             # [m]
    payload_com_z: float = 0.01             # [m]

    def __post_init__(self):
        check_bool("variation.enabled", self.enabled)
        for name, hi in (("start_lateral", 0.2), ("start_yaw", 0.5), ("gyro_noise", 10.0), ("gyro_bias", 10.0),
                         ("accel_noise", 50.0), ("accel_bias", 50.0), ("joint_position_noise", 1.0),
                         ("joint_position_bias", 1.0), ("joint_velocity_noise", 50.0), ("foot_force_noise", 500.0),
                         ("foot_force_gain", 1.0), ("sensor_contact_threshold", 500.0), ("contact_flicker", 0.5),
                         ("payload_com_x", 0.2),
                         ("payload_com_y", 0.2), ("payload_com_z", 0.2)):
            check_number(f"variation.{name}", getattr(self, name), 0.0, hi)
        for name in ("latency_min_ticks", "latency_max_ticks"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 100:
                raise ValueError(f"variation.{name} must be an integer in [0, 100], got {v!r}")
        if self.latency_max_ticks < self.latency_min_ticks:
            raise ValueError(f"variation.latency_max_ticks ({self.latency_max_ticks}) must be >= latency_min_ticks "
                             f"({self.latency_min_ticks})")
        check_number("variation.friction_min", self.friction_min, 0.05, 3.0)
        check_number("variation.friction_max", self.friction_max, self.friction_min, 3.0)
        check_number("variation.payload_mass_min", self.payload_mass_min, -5.0, 20.0)
        check_number("variation.payload_mass_max", self.payload_mass_max, self.payload_mass_min, 20.0)
INTERFACES = ("ros", "unitree_dds")


@dataclass(frozen=True)
class SimParameters:
    # Physics.
    timestep: float = 0.001                 # physics step (physics_dt) [s]
    control_dt: float = 0.002               # one control tick: state out, command in [s]; multiple of timestep
    integrator: str = "implicitfast"        # MuJoCo integrator; implicitfast treats the motors' kd implicitly
    foot_radius: float = 0.022              # contact sphere at each URDF foot frame [m]
    friction: float = 0.9                   # sliding friction of feet, legs and terrain
    contact_timeconst: float = 0.005        # MuJoCo contact solref time constant [s] (>= 2 timesteps)
    impratio: float = 1.0                   # MuJoCo elliptic-cone impedance ratio (>1: stiffer friction)
    joint_damping: float = 0.0              # extra viscous joint damping [N m s/rad]; the URDF has none
    joint_armature: float = 0.0             # extra reflected rotor inertia [kg m^2]; the URDF has none
    contact_force_threshold: float = 1.0    # a foot is "in contact" above this normal force [N]
    # The Go2's motors (docs/sim.md "Motor limits"): torque within the URDF effort limit and, with
    # motor_limits, a torque-speed line reaching zero driving torque at the URDF joint velocity limit.
    motor_limits: bool = True
    # Start state (the trial's defaults; /sim/reset can change them).
    lateral_offset: float = 0.0             # start offset from the beam axis (map start.y) [m]
    yaw_offset: float = 0.0                 # start yaw added to the map's start.yaw [rad]
    seed: int = 0                           # seeds pushes, state noise and the trial's variation
    variation: VariationParameters = field(default_factory=VariationParameters)
    # Watchdog.
    watchdog_timeout: float = 0.1           # sim time without a leg command before damping [s]
    watchdog_kd: float = 2.0                # damping gain while the watchdog holds [N m s/rad]
    hold_until_first_command: bool = True   # robot held at the start pose until the first command
    # Pushes on the trunk (off by default).
    push_enabled: bool = False
    push_force_max: float = 25.0            # force magnitude up to this [N]
    push_force_min: float = 0.0             # and at least this [N] (after the ramp)
    push_torque_max: float = 0.0            # torque magnitude up to this [N m]
    push_duration_min: float = 0.1          # each push is held for a random time in [min, max] [s]
    push_duration_max: float = 0.4
    push_start_time: float = 1.0            # no pushes during the first seconds of a trial [s]
    push_ramp_time: float = 2.0             # envelope ramps from 0 to 1 over this after the start [s]
    push_lateral_only: bool = False         # pushes along world y only (no torque)
    # Noise and latency on the published state (off by default).
    noise_joint_position: float = 0.0       # standard deviations [rad], [rad/s], [m], [rad], ...
    noise_joint_velocity: float = 0.0
    noise_base_position: float = 0.0
    noise_base_orientation: float = 0.0
    noise_base_linear_velocity: float = 0.0
    noise_base_angular_velocity: float = 0.0
    noise_imu_acceleration: float = 0.0
    latency_ticks: int = 0                  # published state is this many control ticks old
    # Fall detection.
    fall_min_base_height: float = 0.15      # base origin above the ground under it [m]
    fall_max_roll: float = 0.6              # [rad]
    fall_max_pitch: float = 0.6             # [rad]

    def __post_init__(self):
        check_number("timestep", self.timestep, 1e-5, 0.01)
        check_number("control_dt", self.control_dt, 1e-5, 0.1)
        ratio = self.control_dt / self.timestep
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ValueError(f"control_dt ({self.control_dt}) must be a whole multiple (>= 1) of "
                             f"timestep ({self.timestep})")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        check_number("foot_radius", self.foot_radius, 0.005, 0.05)
        check_number("friction", self.friction, 0.05, 3.0)
        check_number("contact_timeconst", self.contact_timeconst, 2 * self.timestep, 0.1)
        check_number("impratio", self.impratio, 1.0, 1000.0)
        check_number("joint_damping", self.joint_damping, 0.0, 10.0)
        check_number("joint_armature", self.joint_armature, 0.0, 1.0)
        check_number("contact_force_threshold", self.contact_force_threshold, 0.0, 100.0)
        check_number("lateral_offset", self.lateral_offset, -1.0, 1.0)
        check_number("yaw_offset", self.yaw_offset, -math.pi, math.pi)
        check_bool("motor_limits", self.motor_limits)
        if not isinstance(self.variation, VariationParameters):
            raise ValueError(f"variation must be VariationParameters, got {type(self.variation).__name__}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2 ** 32:
            raise ValueError(f"seed must be an integer in [0, 2^32), got {self.seed!r}")
        check_number("watchdog_timeout", self.watchdog_timeout, 1e-3, 10.0)
        check_number("watchdog_kd", self.watchdog_kd, 1e-3, 100.0)
        check_number("push_force_max", self.push_force_max, 0.0, 1000.0)
        check_number("push_force_min", self.push_force_min, 0.0, self.push_force_max)
        check_number("push_torque_max", self.push_torque_max, 0.0, 200.0)
        check_number("push_duration_min", self.push_duration_min, 1e-3, 10.0)
        check_number("push_duration_max", self.push_duration_max, self.push_duration_min, 10.0)
        check_number("push_start_time", self.push_start_time, 0.0, 1e4)
        check_number("push_ramp_time", self.push_ramp_time, 0.0, 1e4)
        for f in fields(self):
            if f.name.startswith("noise_"):
                check_number(f.name, getattr(self, f.name), 0.0, 10.0)
        if isinstance(self.latency_ticks, bool) or not isinstance(self.latency_ticks, int) \
                or not 0 <= self.latency_ticks <= 1000:
            raise ValueError(f"latency_ticks must be an integer in [0, 1000], got {self.latency_ticks!r}")
        check_number("fall_min_base_height", self.fall_min_base_height, 0.0, 2.0, lo_open=True)
        check_number("fall_max_roll", self.fall_max_roll, 0.0, math.pi, lo_open=True)
        check_number("fall_max_pitch", self.fall_max_pitch, 0.0, math.pi / 2, lo_open=True)

    @classmethod
    def deterministic(cls, **overrides) -> "SimParameters":
        """These parameters with all trial variation off: every seed gives the same trial (unit tests,
        deterministic debugging; df_trial --no-variation)."""
        return cls(variation=VariationParameters(enabled=False), **overrides)

    @property
    def steps_per_tick(self) -> int:
        return int(round(self.control_dt / self.timestep))


@dataclass(frozen=True)
class SimNodeParameters:
    map: str = "maps/beam_0.15.yaml"        # terrain file (relative paths: from the working directory)
    interface: str = "unitree_dds"          # "unitree_dds": the Go2's rt/lowcmd in, rt/lowstate out (the driver's
                                            # link answers, as the robot's); "ros": /leg_command in, state topics
                                            # out (for a controller outside the stack, docs/sim.md)
    dds: DdsParameters = field(default_factory=DdsParameters)   # unitree_dds: where rt/lowcmd, rt/lowstate are
    odom_rate: float = 250.0                # unitree_dds: /mocap/odom (the motion-capture stand-in) rate [Hz of sim
                                            # time]; with interface ros /mocap/odom goes out every tick
    publish_clock: bool = False             # unitree_dds: also publish /clock and stamp /mocap/odom with sim time,
                                            # for a stack on sim time (use_sim_time); interface ros always does
    clock_rate: float = 125.0               # /clock rate [Hz of sim time]: every state is stamped, so the clock
                                            # only drives the nodes' timers; each /clock goes to every node
                                            # (about 50 us of the sim's CPU per subscriber here, docs/sim.md)
    realtime_factor: float = 1.0            # real time: sim seconds per wall second (below 1 for a machine that
                                            # cannot run robot and stack at full speed; then use /clock)
    realtime_priority: int = 0              # real time: SCHED_FIFO priority of the process (1-99), so that the
                                            # simulated robot keeps its clock beside the stack as a robot's own
                                            # computer does; 0: the default scheduler
    synchronous: bool = False               # step only on the leg command answering the last state (unitree_dds:
                                            # the LowCmd echoing its tick; lockstep over the Go2 link)
    sync_timeout: float = 1.0               # [s] wall: a longer wait for that command is reported (lockstep waits on)
    start_subscribers: int = 0              # synchronous: hold the start until /joint_states, /mocap/odom and
                                            # /foot_contacts each have this many matched subscribers;
                                            # unitree_dds: no LowState (real time) or no step (synchronous) until
                                            # /mocap/odom and /sim/status have them
    status_rate: float = 50.0               # /sim/status rate in sim time [Hz]
    diagnostics_period: float = 1.0         # /diagnostics period in wall time [s]
    viewer: bool = False                    # MuJoCo passive viewer (needs a display)
    record_video: str = ""                  # write the trial to this .gif or .mp4 ("" = no video)
    video_fps: float = 25.0
    video_width: int = 480
    video_height: int = 360

    def __post_init__(self):
        if not isinstance(self.map, str) or not self.map:
            raise ValueError("map must be the path of a maps/*.yaml terrain file")
        if self.interface not in INTERFACES:
            raise ValueError(f"interface must be one of {INTERFACES}, got {self.interface!r}")
        if not isinstance(self.dds, DdsParameters):
            raise ValueError(f"dds must be DdsParameters, got {type(self.dds).__name__}")
        check_number("odom_rate", self.odom_rate, 1.0, 1000.0)
        check_number("clock_rate", self.clock_rate, 1.0, 1000.0)
        check_number("realtime_factor", self.realtime_factor, 0.05, 10.0)
        check_bool("publish_clock", self.publish_clock)
        if self.interface == "unitree_dds" and self.realtime_factor != 1.0 and not self.publish_clock:
            raise ValueError(f"realtime_factor {self.realtime_factor:g} with interface unitree_dds needs "
                             "publish_clock true: a stack on the wall clock would see the robot in slow motion")
        check_integer("realtime_priority", self.realtime_priority, 0, 99)
        check_number("sync_timeout", self.sync_timeout, 1e-3, 600.0)
        if isinstance(self.start_subscribers, bool) or not isinstance(self.start_subscribers, int) \
                or not 0 <= self.start_subscribers <= 64:
            raise ValueError(f"start_subscribers must be an integer in [0, 64], got {self.start_subscribers!r}")
        check_number("status_rate", self.status_rate, 0.1, 1000.0)
        check_number("diagnostics_period", self.diagnostics_period, 0.01, 60.0)
        if self.record_video and not self.record_video.lower().endswith((".gif", ".mp4")):
            raise ValueError(f"record_video must end in .gif or .mp4, got {self.record_video!r}")
        check_number("video_fps", self.video_fps, 1.0, 120.0)
        for name in ("video_width", "video_height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 16 <= v <= 4096:
                raise ValueError(f"{name} must be an integer in [16, 4096], got {v!r}")
