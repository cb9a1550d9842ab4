"""Which legs are in stance now, and where a swing foot should be.

The swing curve is df_common.swing's (swing_point_floats on the hot path).

Rule (documented in docs/driver.md): a leg swings while liftoff_time <= t < touchdown_time of the
plan's swing for that leg, and stands otherwise. These are the same times the swing trajectory
(df_common.swing.swing_point) is drawn between, so schedule and trajectory never disagree; with
df_planner's gait timing the rule gives the gait's stance set at every instant, hence plan.contact[k]
(stance at the step's midpoint t0 + (k + 1/2) dt) at each step's midpoint. +inf times: no swing.

Contact events refine the schedule (when use_foot_contacts). "Contact" is the flag held in
touchdown_contact_ticks consecutive states: a Go2 foot sensor's flag flickers (df_sim's trial
variation flips it with probability 0.01 per state), and one flipped flag in the second half of a
swing, about one swing in three, ended it with the foot still in the air (docs/driver.md).
- early touchdown: contact after early_touchdown_phase of the swing ends the swing: stance.
- late touchdown: schedule says stance but no contact since the swing's late part: the foot keeps
  reaching down below the foothold at late_touchdown_rate, until contact or late_touchdown_max_depth.
"""

import math

from df_common.swing import swing_point_floats

STANCE = 0
SWING = 1
LATE = 2          # past the scheduled touchdown, still reaching down for the ground
PHASE_NAMES = {STANCE: "stance", SWING: "swing", LATE: "late touchdown"}
_MAX_DIFF_STEP = 0.01   # [s] longest tick gap over which the swing velocity is differenced


class PlanSwings:
    """The swing data of one plan as plain floats (converted once per plan, read every tick)."""
    __slots__ = ("liftoff_time", "touchdown_time", "liftoff_position", "foothold", "apex")

    def __init__(self, liftoff_time, touchdown_time, liftoff_position, foothold, apex):
        self.liftoff_time = liftoff_time
        self.touchdown_time = touchdown_time
        self.liftoff_position = liftoff_position
        self.foothold = foothold
        self.apex = apex

    @classmethod
    def from_plan(cls, plan):
        return cls([float(x) for x in plan.liftoff_time], [float(x) for x in plan.touchdown_time],
                   [tuple(float(x) for x in p) for p in plan.liftoff_position],
                   [tuple(float(x) for x in p) for p in plan.foothold], float(plan.swing_apex_height))


class SwingTracker:
    """Per-leg memory of the swing being followed (to notice early and late touchdowns)."""

    def __init__(self, early_phase: float, late_rate: float, late_max_depth: float, use_contacts: bool,
                 contact_ticks: int = 1):
        self.early_phase = early_phase
        self.late_rate = late_rate
        self.late_max_depth = late_max_depth
        self.use_contacts = use_contacts
        self.contact_ticks = int(contact_ticks)   # consecutive contact flags that make a touchdown
        self.reset()

    def reset(self):
        self.liftoff_time = None       # identifies the swing being (or last) followed
        self.touchdown_time = math.nan
        self.liftoff_position = (0.0, 0.0, 0.0)
        self.foothold = (0.0, 0.0, 0.0)
        self.apex = 0.0
        self.landed = True
        self._prev = None
        self._contact_run = 0          # consecutive states with the contact flag set, up to now

    def phase(self, swings: PlanSwings, leg: int, t: float, in_contact: bool) -> int:
        """STANCE, SWING or LATE for this leg at time t under the plan's swings. Called once per
        state: in_contact is that state's flag (counted towards contact_ticks)."""
        self._contact_run = self._contact_run + 1 if in_contact else 0
        in_contact = self._contact_run >= self.contact_ticks
        lo = swings.liftoff_time[leg]
        td = swings.touchdown_time[leg]
        if lo <= t < td:
            if self.liftoff_time is None or abs(lo - self.liftoff_time) > 1e-6:
                self.landed = False
            self.liftoff_time = lo
            # the planner may refine the swing while it runs: follow the latest plan
            self.touchdown_time = td
            self.liftoff_position = swings.liftoff_position[leg]
            self.foothold = swings.foothold[leg]
            self.apex = swings.apex
            if self.landed:
                return STANCE
            if self.use_contacts and in_contact and (t - lo) >= self.early_phase * (td - lo):
                self.landed = True
                return STANCE
            return SWING
        if self.landed or self.liftoff_time is None or not t >= self.touchdown_time:
            return STANCE
        # the swing we followed has ended on schedule
        if not self.use_contacts or in_contact:
            self.landed = True
            return STANCE
        if self.late_rate * (t - self.touchdown_time) > self.late_max_depth:
            self.landed = True
            return STANCE
        return LATE

    def target(self, phase: int, t: float):
        """World-frame foot position and velocity targets of a SWING or LATE leg (3-tuples), and the
        acceleration (None when unknown): a backward difference of swing_point's velocity between
        consecutive ticks of the same swing (zero at lift-off, where the curve starts at rest)."""
        p1 = self.foothold
        if phase == LATE:
            depth = self.late_rate * (t - self.touchdown_time)
            self._prev = None
            return (p1[0], p1[1], p1[2] - depth), (0.0, 0.0, -self.late_rate), None
        pos, vel = swing_point_floats(self.liftoff_position, p1, self.apex, self.liftoff_time,
                                      self.touchdown_time, t)
        prev = self._prev
        acc = None
        if prev is not None and prev[0] == self.liftoff_time and 0.0 < t - prev[1] <= _MAX_DIFF_STEP:
            h = t - prev[1]
            pv = prev[2]
            acc = ((vel[0] - pv[0]) / h, (vel[1] - pv[1]) / h, (vel[2] - pv[2]) / h)
        elif t <= self.liftoff_time + _MAX_DIFF_STEP:
            acc = (0.0, 0.0, 0.0)
        self._prev = (self.liftoff_time, t, vel)
        return pos, vel, acc
