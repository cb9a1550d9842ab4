"""The state estimator's per-tick arithmetic, compiled (numba): df_driver.state_estimator's
`StateEstimator.update` checks shapes, formats the messages and builds the RobotState; everything
numeric of one tick happens here in one call, `tick(...)`: finite and frozen input checks, stance
trust, the orientation filter, the leg kinematics of the four legs, the Kalman prediction and
correction (slip gate, NIS) and the figures the fault checks compare. The model, its equations
and its conventions are state_estimator's (its module docstring); this file is its arithmetic.

Why compiled: in numpy a tick was about 90 calls of 1-3 us each on arrays of 4-49 entries (call
overhead, not arithmetic: docs/benchmarks.md, "df_driver: state estimator"); here it is scalar
loops in one function.

State: one float64 buffer per estimator (`new_buffer()`), laid out by `LAYOUT` (name -> offset,
shape); StateEstimator keeps numpy views of its parts (`views(buffer)`). Constants (parameters,
leg geometry) in a second array (`constants(...)`). Flags and figures of the tick come back in
the buffer's `out` part, at the `O_*` indices.

Compilation: `cache=True`, numba's cache beside this file (`__pycache__`) or, where that is not
writable, in the user's cache (`~/.cache/numba`; NUMBA_CACHE_DIR overrides both). The first
StateEstimator in a process loads it, or compiles once when there is none, in its constructor
(`_warm_up`), never inside the 2 ms loop; times and the stale-cache check: docs/driver.md,
"Compiled tick".
"""

import math

import numpy as np
from numba import njit

from df_common.conventions import NUM_JOINTS, NUM_LEGS
from df_common.go2_kinematics import leg_foot_position_and_jacobian
from df_common.rotations import unit_quat_to_matrix_floats

# error_model "numpy": a division by zero gives inf or nan (which the fault checks see), never an
# exception out of the 2 ms loop; and no exception paths in the compiled code
_fk = njit(cache=True, error_model="numpy")(leg_foot_position_and_jacobian)
_quat_matrix = njit(cache=True, error_model="numpy")(unit_quat_to_matrix_floats)

F = 3                        # first foot column of a filter row: p, v, b (accelerometer bias), f_1..4
NS = F + NUM_LEGS            # states per axis
NM = 3 * NUM_LEGS            # measurement rows per axis: f_i - p (4), v (4), f_i (4)

# --- the state buffer ---------------------------------------------------------------------------
# the estimate of a tick, in the order of RobotState's arrays (one copy makes them all)
ST_POSITION = slice(0, 3)
ST_QUATERNION = slice(3, 7)
ST_VELOCITY = slice(7, 10)
ST_ANGULAR_VELOCITY = slice(10, 13)
ST_JOINT_POSITIONS = slice(13, 13 + NUM_JOINTS)
ST_JOINT_VELOCITIES = slice(13 + NUM_JOINTS, 13 + 2 * NUM_JOINTS)
ST_FOOT_FORCES = slice(13 + 2 * NUM_JOINTS, 13 + 2 * NUM_JOINTS + 3 * NUM_LEGS)     # (4, 3) rows, world
ST_YAW = 13 + 2 * NUM_JOINTS + 3 * NUM_LEGS
STATE_SIZE = ST_YAW + 1

_PARTS = (
    ("X", (3, NS)),            # filter state, rows x y z, columns p v b f_1..4
    ("P", (2, NS, NS)),        # covariance per axis group: 0 x and y (shared), 1 z
    ("quat", (4,)),            # orientation estimate, x y z w
    ("bias", (3,)),            # gyro bias, body
    ("onset", (NUM_LEGS,)),    # force-contact onset time per leg (nan: unloaded)
    ("mismatch", (NUM_LEGS,)), # since when force contact and plan disagree (nan: they agree)
    ("trust", (NUM_LEGS,)),    # contact trust of the last tick (after the slip gate)
    ("slipping", (NUM_LEGS,)), # 1: the foot failed the slip gate this tick
    ("rel", (NUM_LEGS, 3)),    # R r_i: foot centres from the base, world
    ("vel", (NUM_LEGS, 3)),    # base velocity from each leg, world
    ("roll", (NUM_LEGS, 3)),   # rolling velocity of each foot centre, world
    ("omega_world", (3,)),     # bias-corrected angular velocity, world
    ("forces", (NUM_LEGS,)),   # foot forces of the last tick (non-finite ones as 0)
    ("last_imu", (10,)),       # the previous IMU reading (quaternion, gyro, accel), for the frozen check
    ("last_enc", (2 * NUM_JOINTS,)),
    ("s", (16,)),              # scalars, S_* below
    ("out", (16,)),            # this tick's flags and figures, O_* below
    ("state", (STATE_SIZE,)),  # the estimate as the RobotState takes it, ST_* below
    ("b", (3, NS)),            # work arrays of the correction: H^T R^-1 (y - H x) per axis,
    ("info", (2, NS, NS)),     # the information matrices,
    ("work", (NS, NS)),        # an inverse's work space,
    ("d2", (NUM_LEGS,)),       # the feet's normalised velocity innovations
    ("reading", (10 + 2 * NUM_JOINTS,)),   # this tick's IMU and encoder readings, for the frozen check
    ("f", (NUM_LEGS,)),        # this tick's foot forces, non-finite ones as 0
)
LAYOUT = {}
_n = 0
for _name, _shape in _PARTS:
    LAYOUT[_name] = (_n, _shape)
    _n += int(np.prod(_shape))
BUFFER_SIZE = _n

_X = LAYOUT["X"][0]
_P = LAYOUT["P"][0]
_QUAT = LAYOUT["quat"][0]
_BIAS = LAYOUT["bias"][0]
_ONSET = LAYOUT["onset"][0]
_MISMATCH = LAYOUT["mismatch"][0]
_TRUST = LAYOUT["trust"][0]
_SLIP = LAYOUT["slipping"][0]
_REL = LAYOUT["rel"][0]
_VEL = LAYOUT["vel"][0]
_ROLL = LAYOUT["roll"][0]
_OMEGA = LAYOUT["omega_world"][0]
_FORCES = LAYOUT["forces"][0]
_LAST_IMU = LAYOUT["last_imu"][0]
_LAST_ENC = LAYOUT["last_enc"][0]
_S = LAYOUT["s"][0]
_O = LAYOUT["out"][0]
_ST = LAYOUT["state"][0]
_B = LAYOUT["b"][0]
_INFO = LAYOUT["info"][0]
_WORK = LAYOUT["work"][0]
_D2 = LAYOUT["d2"][0]
_READING = LAYOUT["reading"][0]
_FNOW = LAYOUT["f"][0]

# scalars (buffer part "s")
S_T = 0                # time of the last update (nan: none yet)
S_INITIALISED = 1      # 1 once foot anchors and ground height are set
S_HEIGHT_FROM_LEGS = 2 # 1: the base height comes from the first update's loaded feet
S_HAVE_Q = 3           # 1 once the orientation is set (reset's or the first IMU reading)
S_YAW_BIAS_VAR = 4     # variance of the gyro's yaw-rate (body z) bias [(rad/s)^2]
S_GROUND = 5           # foot-centre height of a stance foot (ground + foot radius)
S_NIS = 6              # low-passed mean normalised velocity innovation
S_FLIGHT_SINCE = 7     # since when no foot is trusted (nan: one is)
S_IMU_SINCE = 8        # since when the IMU reading is bit-identical (nan: it changes)
S_ENC_SINCE = 9
S_HAVE_LAST = 10       # 1 once last_imu / last_enc hold a reading
S_SLIP_ANY = 11        # 1 while `slipping` has a foot set
S_DT = 12              # the (capped) dt of the last tick
S_STILL = 13           # 1: standing still at the last integrated tick
S_YAW_BIAS_SAMPLES = 14  # still samples fused into the yaw-rate bias since reset

# what `tick` returns
NOMINAL = 0            # integrated, nothing to report
REPORT = 1             # integrated, with something to report (a flag or figure below)
HELD = 2               # nothing integrated: input malformed or not finite, or a repeated stamp

# flags and figures of one tick (buffer part "out")
O_INPUT_BAD = 0        # bit 1: IMU not finite (or a zero quaternion), bit 2: encoders not finite, bit 4: shapes
O_IMU_FROZEN = 1       # seconds the IMU reading has been frozen, when past frozen_input_time (else -1)
O_ENC_FROZEN = 2
O_FORCE_NAN = 3        # 1: a foot force was not finite (taken as 0)
O_REPEAT = 4           # 1: the stamp did not advance, nothing integrated
O_GAP = 5              # the uncapped dt when it exceeded max_tick_gap (else -1)
O_LATE = 6             # bit i: leg i's force contact has disagreed with the plan for too long
O_STILL = 7            # 1: standing still this tick
O_ANY_TRUSTED = 8      # 1: a foot is trusted (> 0.5) after the slip gate
O_VEL_STD = 9          # sqrt of the larger velocity variance of the two axis groups
O_POS_STD = 10
O_X_SUM = 11           # sum of the filter state (non-finite when any entry is)
O_FLIGHT = 12          # seconds without a trusted foot, when past max_flight_time (else -1)
O_YAW = 13             # yaw of the orientation estimate

# constants (the `constants` array)
(K_TILT_TIME, K_GYRO_VAR, K_MAX_BIAS, K_STILL_GYRO, K_STILL_JOINT, K_ACC_NOISE, K_POS_NOISE, K_STANCE_NOISE,
 K_SWING_NOISE, K_R_POS, K_R_VEL, K_HEIGHT_INV_R, K_FOOT_RADIUS, K_BIAS_NOISE, K_FORCE_LOW, K_FORCE_HIGH,
 K_RAMP, K_UNSCHEDULED, K_SLIP_GATE, K_FROZEN_TIME, K_DIV_TIME, K_MISMATCH_TIME, K_MAX_GAP, K_MAX_FLIGHT,
 K_MAX_VEL_STD, K_MAX_POS_STD, K_DIV_NIS, K_GX, K_GY, K_GZ, K_GYRO_BIAS_NOISE, K_TILT_BIAS_TIME,
 K_LEGS) = range(33)
_LEG_STRIDE = 12             # per leg: b, t, c, f (LegGeometry's offsets)


def new_buffer() -> np.ndarray:
    return np.zeros(BUFFER_SIZE)


def views(buffer: np.ndarray) -> dict:
    """name -> a numpy view of that part of the buffer."""
    return {name: buffer[o:o + int(np.prod(shape))].reshape(shape) for name, (o, shape) in LAYOUT.items()}


def constants(params, legs, gravity) -> np.ndarray:
    """The tick's constants from StateEstimatorParameters, the four LegKinematics and the gravity."""
    p = params
    k = np.zeros(K_LEGS + _LEG_STRIDE * NUM_LEGS)
    k[K_TILT_TIME], k[K_GYRO_VAR], k[K_MAX_BIAS] = p.tilt_correction_time, p.gyro_noise ** 2, p.max_gyro_bias
    k[K_GYRO_BIAS_NOISE], k[K_TILT_BIAS_TIME] = p.gyro_bias_noise, p.tilt_bias_time
    k[K_STILL_GYRO], k[K_STILL_JOINT] = p.still_gyro_rate, p.still_joint_speed
    k[K_ACC_NOISE], k[K_POS_NOISE] = p.acceleration_noise, p.position_noise
    k[K_STANCE_NOISE], k[K_SWING_NOISE] = p.stance_foot_noise, p.swing_foot_noise
    k[K_R_POS], k[K_R_VEL] = p.kinematic_position_std ** 2, p.kinematic_velocity_std ** 2
    k[K_HEIGHT_INV_R] = 1.0 / p.foot_height_std ** 2 if p.use_foot_height else 0.0
    k[K_FOOT_RADIUS], k[K_BIAS_NOISE] = p.foot_radius, p.accel_bias_noise
    k[K_FORCE_LOW], k[K_FORCE_HIGH] = p.contact_force_low, p.contact_force_high
    k[K_RAMP], k[K_UNSCHEDULED], k[K_SLIP_GATE] = p.trust_ramp_time, p.unscheduled_contact_trust, p.slip_gate
    k[K_FROZEN_TIME], k[K_DIV_TIME] = p.frozen_input_time, p.divergence_time
    k[K_MISMATCH_TIME], k[K_MAX_GAP], k[K_MAX_FLIGHT] = p.contact_mismatch_time, p.max_tick_gap, p.max_flight_time
    k[K_MAX_VEL_STD], k[K_MAX_POS_STD], k[K_DIV_NIS] = p.max_velocity_std, p.max_position_std, p.divergence_nis
    k[K_GX:K_GZ + 1] = gravity
    for i, leg in enumerate(legs):
        o = K_LEGS + _LEG_STRIDE * i
        g = leg.geometry
        k[o:o + _LEG_STRIDE] = (*g.hip_offset, *g.thigh_offset, *g.calf_offset, *g.foot_offset)
    return k


# --- one tick -------------------------------------------------------------------------------------
@njit(cache=True, error_model="numpy")
def _same_bits(a, b):
    """a and b bit-identical (a reading repeated exactly; -0.0 and 0.0 differ, as in bytes)."""
    ai, bi = a.view(np.int64), b.view(np.int64)
    for j in range(ai.shape[0]):
        if ai[j] != bi[j]:
            return False
    return True


@njit(cache=True, error_model="numpy")
def _frozen(t, t_prev, reading, last, s, since_index, frozen_time, have_last):
    """Seconds the reading has been frozen when past frozen_time, else -1; updates `last`."""
    result = -1.0
    if have_last and _same_bits(reading, last):
        since = s[since_index]
        if math.isnan(since):
            s[since_index] = t if math.isnan(t_prev) else t_prev
        elif t - since >= frozen_time - 1e-9:
            result = t - since
    else:
        s[since_index] = math.nan
    for j in range(reading.shape[0]):
        last[j] = reading[j]
    return result


@njit(cache=True, error_model="numpy")
def _contact_trust(t, k, forces, has_plan, lift, down, onset, mismatch, trust):
    """Per leg: force ramp x touchdown ramp x lift-off ramp (plan), capped off schedule. Returns
    (min trust, max trust, late-leg bits)."""
    lo, span, ramp = k[K_FORCE_LOW], k[K_FORCE_HIGH] - k[K_FORCE_LOW], k[K_RAMP]
    late = 0
    for i in range(NUM_LEGS):
        w = min(max((forces[i] - lo) / span, 0.0), 1.0)
        loaded = w > 0.0
        if loaded:
            if math.isnan(onset[i]):
                onset[i] = t
            if ramp > 0.0:
                w *= min((t - onset[i]) / ramp, 1.0)
        else:
            onset[i] = math.nan
        if has_plan:
            swing = lift[i] <= t < down[i]
            if swing:
                w = min(w, k[K_UNSCHEDULED])
            elif ramp > 0.0 and lift[i] - t < ramp:
                w *= max((lift[i] - t) / ramp, 0.0)
            if swing == loaded:              # loaded in swing, or unloaded in stance
                if math.isnan(mismatch[i]):
                    mismatch[i] = t
                elif t - mismatch[i] >= k[K_MISMATCH_TIME]:
                    late |= 1 << i
            else:
                mismatch[i] = math.nan
        trust[i] = w
    low, high = trust[0], trust[0]
    for i in range(1, NUM_LEGS):
        low, high = min(low, trust[i]), max(high, trust[i])
    return low, high, late


@njit(cache=True, error_model="numpy")
def _orientation(dt, k, imu_q, gyro, dq, trust_min, quat, bias, s):
    """Complementary filter: the bias-corrected gyro integrated, roll and pitch pulled towards the
    IMU's. Returns (R as rows, body angular velocity, still)."""
    n = 1.0 / math.sqrt(imu_q[0] * imu_q[0] + imu_q[1] * imu_q[1] + imu_q[2] * imu_q[2] + imu_q[3] * imu_q[3])
    ix, iy, iz, iw = imu_q[0] * n, imu_q[1] * n, imu_q[2] * n, imu_q[3] * n
    if s[S_HAVE_Q] == 0.0:
        quat[0], quat[1], quat[2], quat[3] = ix, iy, iz, iw
        s[S_HAVE_Q] = 1.0
    gx, gy, gz = gyro[0], gyro[1], gyro[2]
    bx, by, bz = bias[0], bias[1], bias[2]
    # standing still (four feet loaded, body and joints at rest): a zero angular-rate update of yaw.
    # The body does not turn about the vertical, so the gyro's z reading is its bias plus white
    # noise (a scalar Kalman filter: the bias a random walk, the reading's noise gyro_noise), and
    # yaw is held rather than integrated. Roll and pitch rate biases are the tilt correction's
    # integral below (a robot settling on its feet pitches while "still"; gravity sees that).
    dq2 = 0.0
    for j in range(NUM_JOINTS):
        dq2 += dq[j] * dq[j]
    still = (trust_min > 0.5 and max(abs(gx - bx), abs(gy - by), abs(gz - bz)) < k[K_STILL_GYRO]
             and dq2 < NUM_JOINTS * k[K_STILL_JOINT] ** 2)
    if still and dt > 0.0:
        var = s[S_YAW_BIAS_VAR] + k[K_GYRO_BIAS_NOISE] ** 2 * dt
        gain = var / (var + k[K_GYRO_VAR])
        m = k[K_MAX_BIAS]
        bz = min(max(bz + gain * (gz - bz), -m), m)
        bias[2] = bz
        s[S_YAW_BIAS_VAR] = (1.0 - gain) * var
        s[S_YAW_BIAS_SAMPLES] += 1.0
    elif dt > 0.0:
        s[S_YAW_BIAS_VAR] += k[K_GYRO_BIAS_NOISE] ** 2 * dt
    wx, wy, wz = gx - bx, gy - by, (0.0 if still else gz - bz)
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    if dt > 0.0:
        # tilt correction: world z seen in the body, measured (IMU) vs estimated
        mx, my, mz = 2 * (ix * iz - iy * iw), 2 * (iy * iz + ix * iw), 1 - 2 * (ix * ix + iy * iy)
        ex, ey, ez = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
        c = 1.0 / k[K_TILT_TIME]
        tx, ty, tz = my * ez - mz * ey, mz * ex - mx * ez, mx * ey - my * ex
        ax = (wx + c * tx) * dt
        ay = (wy + c * ty) * dt
        az = (wz + c * tz) * dt
        # the roll and pitch rate biases: the tilt correction's integral (Mahony's filter; the
        # correction is perpendicular to the vertical, so yaw's bias is left to the stance windows)
        g, m = c * dt / k[K_TILT_BIAS_TIME], k[K_MAX_BIAS]
        bias[0] = min(max(bias[0] - g * tx, -m), m)
        bias[1] = min(max(bias[1] - g * ty, -m), m)
        if not still:
            bias[2] = min(max(bias[2] - g * tz, -m), m)
        angle = math.sqrt(ax * ax + ay * ay + az * az)
        if angle > 1e-12:
            h = math.sin(0.5 * angle) / angle
            cx, cy, cz, cw = ax * h, ay * h, az * h, math.cos(0.5 * angle)
            x, y, z, w = (w * cx + x * cw + y * cz - z * cy, w * cy - x * cz + y * cw + z * cx,
                          w * cz + x * cy - y * cx + z * cw, w * cw - x * cx - y * cy - z * cz)
            n = 1.0 / math.sqrt(x * x + y * y + z * z + w * w)
            x, y, z, w = x * n, y * n, z * n, w * n
        quat[0], quat[1], quat[2], quat[3] = x, y, z, w
    return _quat_matrix((x, y, z, w)), (wx, wy, wz), still


@njit(cache=True, error_model="numpy")
def _kinematics(k, R, omega, q, dq, rel, vel, roll):
    """Per leg, world frame: the foot centre from the base (rel), the base velocity the leg
    implies (vel: -(w x r + J dq), plus the rolling of the foot sphere) and that rolling (roll)."""
    wx, wy, wz = omega
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    r_foot = k[K_FOOT_RADIUS]
    for i in range(NUM_LEGS):
        o = K_LEGS + _LEG_STRIDE * i
        a, b, c = q[3 * i], q[3 * i + 1], q[3 * i + 2]
        da, db, dc = dq[3 * i], dq[3 * i + 1], dq[3 * i + 2]
        (rx, ry, rz), (j0, j1, j2) = _fk(a, b, c, (k[o], k[o + 1], k[o + 2]), (k[o + 3], k[o + 4], k[o + 5]),
                                         (k[o + 6], k[o + 7], k[o + 8]), (k[o + 9], k[o + 10], k[o + 11]))
        # foot-centre velocity relative to the base, body frame: w x r + J dq
        ux = wy * rz - wz * ry + j0[0] * da + j0[1] * db + j0[2] * dc
        uy = wz * rx - wx * rz + j1[0] * da + j1[1] * db + j1[2] * dc
        uz = wx * ry - wy * rx + j2[0] * da + j2[1] * db + j2[2] * dc
        rel[i, 0] = r00 * rx + r01 * ry + r02 * rz
        rel[i, 1] = r10 * rx + r11 * ry + r12 * rz
        rel[i, 2] = r20 * rx + r21 * ry + r22 * rz
        vel[i, 0] = -(r00 * ux + r01 * uy + r02 * uz)
        vel[i, 1] = -(r10 * ux + r11 * uy + r12 * uz)
        vel[i, 2] = -(r20 * ux + r21 * uy + r22 * uz)
        if r_foot > 0.0:
            # the calf's angular velocity, body: w + e_x dq_hip + Rx(q_hip) e_y (dq_thigh + dq_calf);
            # rolling without slipping on level ground: the centre moves with r (w_calf x e_z)
            pitch_rate = db + dc
            cx, cy, cz = wx + da, wy + math.cos(a) * pitch_rate, wz + math.sin(a) * pitch_rate
            roll[i, 0] = (r10 * cx + r11 * cy + r12 * cz) * r_foot
            roll[i, 1] = -(r00 * cx + r01 * cy + r02 * cz) * r_foot
            roll[i, 2] = 0.0
            vel[i, 0] += roll[i, 0]
            vel[i, 1] += roll[i, 1]


@njit(cache=True, error_model="numpy")
def _initialise(k, trust, rel, X, P, s):
    """Foot anchors from the first kinematics; the base height too when reset gave no position."""
    n, total, low = 0, 0.0, np.inf
    for i in range(NUM_LEGS):
        low = min(low, rel[i, 2])
        if trust[i] > 0.0:
            n += 1
            total += rel[i, 2]
    if s[S_HEIGHT_FROM_LEGS] != 0.0:
        # odom on the ground below the robot: the loaded feet's centres one foot radius above it
        X[2, 0] = k[K_FOOT_RADIUS] - (total / n if n else low)
    n, total, low = 0, 0.0, np.inf
    for i in range(NUM_LEGS):
        for a in range(3):
            X[a, F + i] = X[a, 0] + rel[i, a]
        low = min(low, X[2, F + i])
        if trust[i] > 0.0:
            n += 1
            total += X[2, F + i]
    s[S_GROUND] = total / n if n else low
    for g in range(2):
        for i in range(NUM_LEGS):
            for j in range(NUM_LEGS):
                P[g, F + i, F + j] = k[K_R_POS] if i == j else 0.0
    s[S_INITIALISED] = 1.0


@njit(cache=True, error_model="numpy")
def _predict(dt, k, R, accel, trust, roll, X, P):
    """x <- A x + B u (the IMU's world acceleration less the bias), P <- A P A^T + Q, with
    A = I + dt [p <- v] - dt [v <- b] per axis."""
    for a in range(3):
        acc = R[a][0] * accel[0] + R[a][1] * accel[1] + R[a][2] * accel[2]
        acc += k[K_GX + a]
        acc -= X[a, 2]
        X[a, 0] += X[a, 1] * dt + (0.5 * dt * dt) * acc
        X[a, 1] += acc * dt
        if k[K_FOOT_RADIUS] > 0.0:
            for i in range(NUM_LEGS):
                X[a, F + i] += roll[i, a] * dt
    q_swing = dt * k[K_SWING_NOISE] ** 2
    q_blend = dt * (k[K_STANCE_NOISE] ** 2 - k[K_SWING_NOISE] ** 2)
    q0, q1, q2 = k[K_POS_NOISE] ** 2 * dt, k[K_ACC_NOISE] ** 2 * dt, k[K_BIAS_NOISE] ** 2 * dt
    for g in range(2):
        Pg = P[g]
        # rows: A P
        for j in range(NS):
            Pg[0, j] = Pg[0, j] + dt * Pg[1, j]
            Pg[1, j] = Pg[1, j] - dt * Pg[2, j]
        # columns: (A P) A^T
        for i in range(NS):
            Pg[i, 0] = Pg[i, 0] + dt * Pg[i, 1]
            Pg[i, 1] = Pg[i, 1] - dt * Pg[i, 2]
        Pg[0, 0] += q0
        Pg[1, 1] += q1
        Pg[2, 2] += q2
        for i in range(NUM_LEGS):
            Pg[F + i, F + i] += trust[i] * q_blend + q_swing


@njit(cache=True, error_model="numpy")
def _spd_inverse(A, out):
    """out = A^-1 for a symmetric positive definite A (Cholesky, in place of A's lower triangle)."""
    n = A.shape[0]
    for j in range(n):
        d = A[j, j]
        for m in range(j):
            d -= A[j, m] * A[j, m]
        d = math.sqrt(d) if d > 0.0 else math.nan
        A[j, j] = d
        for i in range(j + 1, n):
            v = A[i, j]
            for m in range(j):
                v -= A[i, m] * A[j, m]
            A[i, j] = v / d
    # out <- L^-1 (lower), then A^-1 = L^-T L^-1
    for j in range(n):
        for i in range(n):
            out[i, j] = 0.0
        out[j, j] = 1.0 / A[j, j]
        for i in range(j + 1, n):
            v = 0.0
            for m in range(j, i):
                v -= A[i, m] * out[m, j]
            out[i, j] = v / A[i, i]
    for i in range(n):
        for j in range(i + 1):
            v = 0.0
            for m in range(i, n):
                v += out[m, i] * out[m, j]
            A[i, j] = v
    for i in range(n):
        for j in range(i + 1):
            out[i, j] = A[i, j]
            out[j, i] = A[i, j]


@njit(cache=True, error_model="numpy")
def _correct(k, dt, trust, rel, vel, X, P, slipping, s, b, info, work, d2):
    """The measurement update in information form: P+ = (P^-1 + H^T R^-1 H)^-1,
    x+ = x + P+ H^T R^-1 (y - H x), per axis group, after the slip gate. Returns any_trusted."""
    r_vel = k[K_R_VEL]
    # slip gate: each trusted foot's velocity against the prediction (axes independent)
    inv_h, inv_z = 1.0 / (P[0, 1, 1] + r_vel), 1.0 / (P[1, 1, 1] + r_vel)
    n_fail, n_trusted = 0, 0
    for i in range(NUM_LEGS):
        ex, ey, ez = vel[i, 0] - X[0, 1], vel[i, 1] - X[1, 1], vel[i, 2] - X[2, 1]
        d2[i] = ex * ex * inv_h + ey * ey * inv_h + ez * ez * inv_z
        if trust[i] > 0.5:
            n_trusted += 1
            if d2[i] > k[K_SLIP_GATE]:
                n_fail += 1
    if n_fail > 0 and n_fail < n_trusted:
        # slipping feet: ignored this tick, and their anchors re-made from the base (f_i = p + R r_i,
        # with p's covariance), so that the distance slipped never pulls the base afterwards
        s[S_SLIP_ANY] = 1.0
        for i in range(NUM_LEGS):
            fail = trust[i] > 0.5 and d2[i] > k[K_SLIP_GATE]
            slipping[i] = 1.0 if fail else 0.0
            if fail:
                trust[i] = 0.0
                c = F + i
                for a in range(3):
                    X[a, c] = X[a, 0] + rel[i, a]
                for g in range(2):
                    for j in range(NS):
                        P[g, c, j] = P[g, 0, j]
                    for j in range(NS):
                        P[g, j, c] = P[g, j, 0]
                    P[g, c, c] += k[K_R_POS]
        n_trusted -= n_fail
    elif s[S_SLIP_ANY] != 0.0:
        for i in range(NUM_LEGS):
            slipping[i] = 0.0
        s[S_SLIP_ANY] = 0.0
    if n_trusted:
        total = 0.0
        for i in range(NUM_LEGS):
            if trust[i] > 0.5:
                total += d2[i]
        s[S_NIS] += min(1.0, dt / k[K_DIV_TIME]) * (total / (3.0 * n_trusted) - s[S_NIS])
    # row weights R^-1: a foot's standard deviations are divided by its trust, so at trust 0 its rows
    # carry nothing (a small weight per row is not small at 500 Hz: it would steer the estimate
    # within a second); per axis a: H^T R^-1 (y - H x) into b, H^T R^-1 H added to P^-1
    for a in range(3):
        for j in range(NS):
            b[a, j] = 0.0
    for g in range(2):
        for i in range(NS):
            for j in range(NS):
                work[i, j] = P[g, i, j]
        _spd_inverse(work, info[g])
    inv_pos, inv_vel = 1.0 / k[K_R_POS], 1.0 / r_vel
    for i in range(NUM_LEGS):
        w = max(trust[i], 1e-6)
        w *= w
        wp, wv, wh = inv_pos * w, inv_vel * w, k[K_HEIGHT_INV_R] * w
        c = F + i
        for a in range(3):
            e = (rel[i, a] - (X[a, c] - X[a, 0])) * wp        # f_i - p
            b[a, 0] -= e
            b[a, c] += e
            b[a, 1] += (vel[i, a] - X[a, 1]) * wv             # v
        b[2, c] += (s[S_GROUND] - X[2, c]) * wh               # f_i,z on flat ground
        for g in range(2):
            info[g, 0, 0] += wp
            info[g, c, c] += wp
            info[g, 0, c] -= wp
            info[g, c, 0] -= wp
            info[g, 1, 1] += wv
        info[1, c, c] += wh
    for g in range(2):
        _spd_inverse(info[g], work)
        for i in range(NS):
            for j in range(NS):
                P[g, i, j] = work[i, j]
    for a in range(3):
        Pg = P[0] if a < 2 else P[1]
        for j in range(NS):
            v = 0.0
            for m in range(NS):
                v += b[a, m] * Pg[m, j]
            X[a, j] += v
    return n_trusted > 0


@njit(cache=True, error_model="numpy")
def tick(t, imu_q, gyro, accel, q, dq, forces, has_plan, lift, down, k, buf, contact):
    """One update of the estimator's state in `buf` (see LAYOUT): flags and figures in its `out`
    part, the estimate in its `state` part and `contact` (trust > 0.5). Returns NOMINAL, REPORT
    or HELD."""
    X = buf[_X:_X + 3 * NS].reshape((3, NS))
    P = buf[_P:_P + 2 * NS * NS].reshape((2, NS, NS))
    quat, bias = buf[_QUAT:_QUAT + 4], buf[_BIAS:_BIAS + 3]
    onset, mismatch = buf[_ONSET:_ONSET + NUM_LEGS], buf[_MISMATCH:_MISMATCH + NUM_LEGS]
    trust, slipping = buf[_TRUST:_TRUST + NUM_LEGS], buf[_SLIP:_SLIP + NUM_LEGS]
    rel = buf[_REL:_REL + 3 * NUM_LEGS].reshape((NUM_LEGS, 3))
    vel = buf[_VEL:_VEL + 3 * NUM_LEGS].reshape((NUM_LEGS, 3))
    roll = buf[_ROLL:_ROLL + 3 * NUM_LEGS].reshape((NUM_LEGS, 3))
    s, out = buf[_S:_S + 16], buf[_O:_O + 16]
    for j in range(16):
        out[j] = 0.0
    out[O_IMU_FROZEN] = out[O_ENC_FROZEN] = out[O_GAP] = out[O_FLIGHT] = -1.0
    if (imu_q.shape[0] != 4 or gyro.shape[0] != 3 or accel.shape[0] != 3 or q.shape[0] != NUM_JOINTS
            or dq.shape[0] != NUM_JOINTS or forces.shape[0] != NUM_LEGS or lift.shape[0] != NUM_LEGS
            or down.shape[0] != NUM_LEGS):
        out[O_INPUT_BAD] = 4
        return HELD
    # a NaN or inf anywhere makes the sum of squares non-finite (readings are far below overflow)
    qq = imu_q[0] * imu_q[0] + imu_q[1] * imu_q[1] + imu_q[2] * imu_q[2] + imu_q[3] * imu_q[3]
    imu2 = qq
    for j in range(3):
        imu2 += gyro[j] * gyro[j] + accel[j] * accel[j]
    enc2 = 0.0
    for j in range(NUM_JOINTS):
        enc2 += q[j] * q[j] + dq[j] * dq[j]
    bad = 0
    if not (math.isfinite(imu2) and qq > 0.25):
        bad |= 1
    if not math.isfinite(enc2):
        bad |= 2
    out[O_INPUT_BAD] = bad
    if bad:
        return HELD
    t_prev = s[S_T]
    if k[K_FROZEN_TIME] > 0.0:
        imu, enc = buf[_READING:_READING + 10], buf[_READING + 10:_READING + 10 + 2 * NUM_JOINTS]
        for j in range(4):
            imu[j] = imu_q[j]
        for j in range(3):
            imu[4 + j], imu[7 + j] = gyro[j], accel[j]
        for j in range(NUM_JOINTS):
            enc[j], enc[NUM_JOINTS + j] = q[j], dq[j]
        have_last = s[S_HAVE_LAST] != 0.0
        out[O_IMU_FROZEN] = _frozen(t, t_prev, imu, buf[_LAST_IMU:_LAST_IMU + 10], s, S_IMU_SINCE,
                                    k[K_FROZEN_TIME], have_last)
        out[O_ENC_FROZEN] = _frozen(t, t_prev, enc, buf[_LAST_ENC:_LAST_ENC + 2 * NUM_JOINTS], s, S_ENC_SINCE,
                                    k[K_FROZEN_TIME], have_last)
        s[S_HAVE_LAST] = 1.0
    f = buf[_FNOW:_FNOW + NUM_LEGS]
    for i in range(NUM_LEGS):
        if math.isfinite(forces[i]):
            f[i] = forces[i]
        else:
            f[i] = 0.0
            out[O_FORCE_NAN] = 1.0
    initialised = s[S_INITIALISED] != 0.0
    if math.isnan(t_prev) or not initialised:
        dt = 0.0
    else:
        dt = t - t_prev
        if dt <= 0.0:                      # a repeated stamp: nothing new to integrate
            out[O_REPEAT] = 1.0
            return HELD
        if dt > k[K_MAX_GAP]:
            out[O_GAP] = dt
            dt = k[K_MAX_GAP]
    s[S_T] = t
    s[S_DT] = dt
    for i in range(NUM_LEGS):
        buf[_FORCES + i] = f[i]

    trust_min, trust_max, late = _contact_trust(t, k, f, has_plan, lift, down, onset, mismatch, trust)
    out[O_LATE] = late
    R, omega, still = _orientation(dt, k, imu_q, gyro, dq, trust_min, quat, bias, s)
    out[O_STILL] = s[S_STILL] = 1.0 if still else 0.0
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    wx, wy, wz = omega
    buf[_OMEGA] = r00 * wx + r01 * wy + r02 * wz
    buf[_OMEGA + 1] = r10 * wx + r11 * wy + r12 * wz
    buf[_OMEGA + 2] = r20 * wx + r21 * wy + r22 * wz
    _kinematics(k, R, omega, q, dq, rel, vel, roll)
    any_trusted = trust_max > 0.5
    if not initialised:
        _initialise(k, trust, rel, X, P, s)
    else:
        _predict(dt, k, R, accel, trust, roll, X, P)
        any_trusted = _correct(k, dt, trust, rel, vel, X, P, slipping, s, buf[_B:_B + 3 * NS].reshape((3, NS)),
                               buf[_INFO:_INFO + 2 * NS * NS].reshape((2, NS, NS)),
                               buf[_WORK:_WORK + NS * NS].reshape((NS, NS)), buf[_D2:_D2 + NUM_LEGS])
    # the figures the fault checks compare with their bounds
    out[O_ANY_TRUSTED] = 1.0 if any_trusted else 0.0
    out[O_VEL_STD] = math.sqrt(max(P[0, 1, 1], P[1, 1, 1]))
    out[O_POS_STD] = math.sqrt(max(P[0, 0, 0], P[1, 0, 0]))
    x_sum = 0.0
    for a in range(3):
        for j in range(NS):
            x_sum += X[a, j]
    out[O_X_SUM] = x_sum
    if any_trusted:
        s[S_FLIGHT_SINCE] = math.nan
    elif math.isnan(s[S_FLIGHT_SINCE]):
        s[S_FLIGHT_SINCE] = t
    elif t - s[S_FLIGHT_SINCE] >= k[K_MAX_FLIGHT]:
        out[O_FLIGHT] = t - s[S_FLIGHT_SINCE]
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    out[O_YAW] = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    # the estimate
    st = buf[_ST:_ST + STATE_SIZE]
    for a in range(3):
        st[a] = X[a, 0]
        st[7 + a] = X[a, 1]
        st[10 + a] = buf[_OMEGA + a]
    for j in range(4):
        st[3 + j] = quat[j]
    for j in range(NUM_JOINTS):
        st[13 + j], st[13 + NUM_JOINTS + j] = q[j], dq[j]
    for i in range(NUM_LEGS):
        o = 13 + 2 * NUM_JOINTS + 3 * i
        st[o], st[o + 1], st[o + 2] = 0.0, 0.0, f[i]
        contact[i] = trust[i] > 0.5
    st[ST_YAW] = out[O_YAW]
    report = (out[O_IMU_FROZEN] >= 0.0 or out[O_ENC_FROZEN] >= 0.0 or out[O_FORCE_NAN] != 0.0 or out[O_GAP] >= 0.0
              or late != 0 or out[O_FLIGHT] >= 0.0 or not math.isfinite(out[O_X_SUM] + x + y + z + w)
              or not (out[O_VEL_STD] <= k[K_MAX_VEL_STD] and out[O_POS_STD] <= k[K_MAX_POS_STD]
                      and s[S_NIS] <= k[K_DIV_NIS]))
    return REPORT if report else NOMINAL


def compile_afresh():
    """Drop numba's cached code of every compiled function here and compile them again: numba's
    cache checks this file's own stamp, not those of the functions it compiles from go2_kinematics
    and rotations, so an edit there can leave a stale tick (StateEstimator's warm-up finds it)."""
    from numba.core.dispatcher import Dispatcher
    compiled = [f for f in globals().values() if isinstance(f, Dispatcher)]
    for f in compiled:
        f._cache.flush()
    callees_first = [_fk, _quat_matrix] + [f for f in compiled if f not in (_fk, _quat_matrix, tick)] + [tick]
    for f in callees_first:
        if f.overloads or f is tick:
            f.recompile()
