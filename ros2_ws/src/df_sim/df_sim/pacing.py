"""Wall-clock bookkeeping of the sim node, ROS-free: real-time pacing, the real-time factor, and
the synchronous mode's matching of leg commands to the states they answer."""

from collections import deque


class RealtimeFactor:
    """Sim seconds per wall second over the last `window` wall seconds."""

    def __init__(self, window: float = 1.0):
        self.window = float(window)
        self._samples = deque()
        self.value = 0.0

    def reset(self) -> None:
        self._samples.clear()
        self.value = 0.0

    def update(self, wall: float, sim: float) -> float:
        s = self._samples
        s.append((wall, sim))
        while len(s) > 2 and wall - s[1][0] >= self.window:
            s.popleft()
        if len(s) >= 2 and wall - s[0][0] > 0:
            self.value = (sim - s[0][1]) / (wall - s[0][0])
        return self.value


class RealtimePacer:
    """When each control tick is due in wall time so that sim time follows the wall clock (at
    `factor` sim seconds per wall second). After a
    lag of more than `max_lag` (a loaded CPU), the schedule restarts from now instead of racing
    to catch up."""

    def __init__(self, max_lag: float = 0.1, factor: float = 1.0):
        self.max_lag = float(max_lag)
        self.factor = float(factor)         # sim seconds per wall second
        self._wall0 = None
        self._sim0 = 0.0
        self.rebases = 0

    def restart(self, wall: float, sim: float) -> None:
        self._wall0, self._sim0 = wall, sim

    def deadline(self, wall_now: float, sim_next: float) -> float:
        """Wall time at which the tick that ends at sim_next is due."""
        if self._wall0 is None:
            self.restart(wall_now, sim_next)
        due = self._wall0 + (sim_next - self._sim0) / self.factor
        if wall_now - due > self.max_lag:
            self.restart(wall_now, sim_next)
            self.rebases += 1
            due = wall_now
        return due


class CommandMatcher:
    """Synchronous mode: which published state a leg command answers, by its exact stamp
    (sec, nanosec). Remembers the last `history` published stamps."""

    def __init__(self, history: int = 500):
        self._order = deque(maxlen=history)
        self._known = set()
        self.latest = None

    def clear(self) -> None:
        self._order.clear()
        self._known.clear()
        self.latest = None

    def published(self, key) -> None:
        if key == self.latest:
            return
        if len(self._order) == self._order.maxlen:
            self._known.discard(self._order[0])
        self._order.append(key)
        self._known.add(key)
        self.latest = key

    def answers_latest(self, key) -> bool:
        return key == self.latest

    def answers_recent(self, key) -> bool:
        return key in self._known
