"""The Go2 link's two ends inside one process: rt/lowstate and rt/lowcmd as in-memory queues, with
the methods of df_go2.dds.LowLevelChannel that the robot link and the simulated Go2 use (write,
take, take_timed, wait, closed, close).

Why: the one-process fast path (df_bringup.fast_loop) runs the same robot link and the same
simulated Go2 as a lockstep trial through the nodes, frame for frame (CRC, float32 and int16
fields, the safety core's gating), without DDS: a sample written on one end is taken, in order, on
the other. One thread drives both ends in turn, so nothing here blocks: `wait` only says whether a
sample is there."""

from collections import deque


class MemoryChannel:
    """One end: writes into the other end's inbox, takes from its own."""

    def __init__(self):
        self.inbox = deque()
        self.peer = None
        self._closed = False

    @property
    def closed(self) -> bool:
        return self._closed

    def write(self, sample: bytes):
        if self._closed or self.peer is None:
            from df_go2.dds import ChannelError

            raise ChannelError("memory channel is closed or has no other end")
        self.peer.inbox.append(bytes(sample))

    def take(self, max_samples: int = 64) -> list:
        taken = []
        while self.inbox and len(taken) < max_samples:
            taken.append(self.inbox.popleft())
        return taken

    def take_timed(self, max_samples: int = 64) -> list:
        """As take(), each sample with source timestamp 0 (no wall clock in between)."""
        return [(data, 0) for data in self.take(max_samples)]

    def wait(self, timeout: float) -> bool:
        return bool(self.inbox)

    def close(self):
        self._closed = True


def memory_channel_pair():
    """(controller end, robot end): what one writes the other takes."""
    controller, robot = MemoryChannel(), MemoryChannel()
    controller.peer, robot.peer = robot, controller
    return controller, robot
