"""How fast the body turned about the vertical while its feet stood, for the gyro's yaw-rate bias
(ROS-free).

The estimator's zero angular-rate update (estimator_kernel, `_orientation`) takes the gyro's z
reading of every still tick as bias plus noise: the body is assumed not to turn. A robot settling
on its feet after the stand-up does turn, slowly: measured on the estimator bench (trot 0.75,
seed 0), the body yawed at -1.6 mrad/s on average over its 370 still ticks (+12 mrad/s in the
first 0.2 s, -3 mrad/s later). That rate went into the bias, and the bias error turned into 1.0
deg of yaw and 3 cm of lateral drift over the crossing (docs/benchmarks.md). The gyro cannot tell
so slow a turn from its bias. The planted feet can: their positions from the base in yaw-free
axes (world axes turned back by the estimated yaw, from the encoders) turn by minus the body's
true turn.

PlantedTurn follows a window in which all four feet stay loaded, in blocks of BLOCK_TICKS ticks.
At the end of each block it fits the turn between the feet's mean positions of that block and of
the one before (a 2-D Procrustes fit over the four feet), and hands back the correction of the
bias: that turn rate times the share of the bias that the still ticks of the block (and of the
window's first block, which had no rate of its own) still hold. In a scalar Kalman filter that
share is one minus the product of (variance after / variance before) over those ticks, times the
same product over the ticks fused since. It also hands back the turn that the held yaw missed:
the rate times the time the block's still ticks held it. The encoders' noise averages out over a
block, and their bias cancels in the difference.
"""

import math

from df_common.conventions import NUM_LEGS
from df_common.rotations import wrap_angle

BLOCK_TICKS = 25          # ticks averaged into one block (50 ms at 500 Hz: the settling turn changes within 0.2 s)


def planar_rotation(before, after) -> float:
    """The rotation about the vertical [rad] that best takes the points `before` (n, 2) to `after`
    (n, 2), each about its own centroid (least squares)."""
    n = len(before)
    ax, ay = sum(p[0] for p in before) / n, sum(p[1] for p in before) / n
    bx, by = sum(p[0] for p in after) / n, sum(p[1] for p in after) / n
    cross = dot = 0.0
    for (x0, y0), (x1, y1) in zip(before, after):
        x0, y0, x1, y1 = x0 - ax, y0 - ay, x1 - bx, y1 - by
        cross += x0 * y1 - y0 * x1
        dot += x0 * x1 + y0 * y1
    return math.atan2(cross, dot)


class PlantedTurn:
    """`add(t, rel, yaw, kept, held)` on every tick with all four feet loaded, with the feet's
    positions from the base (NUM_LEGS rows, x and y first, world axes), the estimate's yaw they
    are in (a block's mean is turned back by the block's mean yaw: within 50 ms of standing the
    estimated yaw moves by far less than the turns measured), `kept`, the share of the yaw-rate bias
    the tick left as it was (the scalar Kalman filter's variance after / before a still tick's
    update; 1 for a tick that fused nothing), and `held`, the seconds the tick held the yaw (its dt
    on a still tick, else 0). It returns (the correction to subtract from the bias [rad/s], the turn
    to add to the yaw [rad]), both 0 but when a block's rate is known. `end()` when a foot unloads:
    it returns the last block's corrections (its rate from the block before) and closes the window;
    the block then under way is dropped (its ticks keep what they fused). Plain floats: it runs in
    the estimator's 2 ms tick."""

    def __init__(self):
        self._sum = [0.0] * (2 * NUM_LEGS)    # x, y of each foot, summed over the block under way
        self._sum_t = 0.0
        self._yaw0 = 0.0               # the block's first yaw; its yaws are summed as turns from it
        self._sum_yaw = 0.0            # (a plain sum would break where the yaw wraps at +-pi)
        self._count = 0
        self._kept = 1.0               # product over the block under way
        self._held = 0.0               # [s] yaw held in the block under way
        self._blocks = []              # the last two closed blocks: (mean feet [(x, y)], mean t)
        self._pending = (0.0, 0.0)     # the newest closed block's (share held now, yaw held [s])
        self.last_rate = math.nan      # [rad/s] the newest turn rate fitted (diagnostics, tests)

    @property
    def active(self) -> bool:
        return self._count > 0 or bool(self._blocks)

    def _corrections(self, a, b):
        # the feet, fixed on the ground, turn by minus the body's turn
        self.last_rate = rate = -planar_rotation(a[0], b[0]) / (b[1] - a[1])
        share, held = self._pending
        return rate * share, rate * held

    def _restart_block(self):
        self._sum = [0.0] * (2 * NUM_LEGS)
        self._sum_t, self._sum_yaw, self._count, self._kept, self._held = 0.0, 0.0, 0, 1.0, 0.0

    def end(self):
        blocks = self._blocks
        corrections = self._corrections(blocks[-2], blocks[-1]) if len(blocks) == 2 else (0.0, 0.0)
        self._restart_block()
        self._blocks, self._pending = [], (0.0, 0.0)
        return corrections

    def add(self, t: float, rel, yaw: float = 0.0, kept: float = 1.0, held: float = 0.0):
        acc = self._sum
        for i in range(NUM_LEGS):
            acc[2 * i] += rel[i][0]
            acc[2 * i + 1] += rel[i][1]
        self._sum_t += t
        if self._count == 0:
            self._yaw0 = yaw
        self._sum_yaw += wrap_angle(yaw - self._yaw0)
        self._count += 1
        if kept != 1.0:
            self._kept *= kept
            self._pending = (self._pending[0] * kept, self._pending[1])
        self._held += held
        if self._count < BLOCK_TICKS:
            return 0.0, 0.0
        # the block's mean feet in yaw-free axes (turned back by the mean yaw): they turn by minus
        # the body's true turn, whatever the estimate's yaw did meanwhile
        n = self._count
        mean_yaw = self._yaw0 + self._sum_yaw / n
        c, s = math.cos(mean_yaw), math.sin(mean_yaw)
        feet = [((c * acc[2 * i] + s * acc[2 * i + 1]) / n, (c * acc[2 * i + 1] - s * acc[2 * i]) / n)
                for i in range(NUM_LEGS)]
        block = (feet, self._sum_t / n)
        closed = (1.0 - self._kept, self._held)
        self._restart_block()
        blocks = self._blocks
        # the block before this one: its rate from its neighbours (the first block: from itself and
        # this one)
        corrections = self._corrections(blocks[0], block) if blocks else (0.0, 0.0)
        self._blocks = (blocks + [block])[-2:]
        self._pending = closed
        return corrections
