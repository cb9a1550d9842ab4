"""Struct-based (numpy) encoding of the Go2 messages, byte-for-byte what CycloneDDS produces.

A message is a dict from field path to value: "level_flag" -> int, "head" -> (2,) uint8,
"motor_cmd.q" -> (20,) float32, "motor_cmd.reserve" -> (20, 3) uint32, "imu_state.quaternion" -> (4,).
`Codec(LOW_CMD)` encodes such a dict to the CDR sample CycloneDDS writes (4-byte encapsulation
header + payload, padded to 4 bytes) and decodes one back; `Codec(LOW_CMD, rules="c")` gives the
C memory image the CRC is computed over. A codec owns one scratch buffer: not thread-safe, keep one
per thread. Cost: tens of microseconds per message instead of the 0.2-0.9 ms of cyclonedds-python's
own serializer.
"""

import numpy as np

from df_go2.layout import LOW_CMD, LOW_STATE, Struct, compute_layout

# Encapsulation identifiers (RTPS 2.3 / XTypes 1.3): what Cyclone 0.10 writes for these final types
# is CDR_LE (XCDR1, little-endian); PLAIN_CDR2_LE (XCDR2) lays them out identically.
CDR_LE = b"\x00\x01"
CDR2_LE = b"\x00\x07"
CDR_BE_IDS = (b"\x00\x00", b"\x00\x06")
HEADER = CDR_LE + b"\x00\x00"
HEADER_SIZE = 4      # [bytes] the CDR encapsulation header


class DecodeError(ValueError):
    """A sample that is not a little-endian CDR payload of the expected type and size."""


def _runs(offsets):
    """Split element offsets into runs of constant stride: [(first element, n, start, stride)]."""
    runs, k = [], 0
    while k < len(offsets):
        if k + 1 < len(offsets):
            stride = offsets[k + 1] - offsets[k]
            n = 2
            while k + n < len(offsets) and offsets[k + n] - offsets[k + n - 1] == stride:
                n += 1
        else:
            stride, n = 0, 1
        runs.append((k, n, offsets[k], stride))
        k += n
    return runs


class Codec:
    """Encoder/decoder of one struct under one layout ("cdr": wire sample with header; "c": memory)."""

    def __init__(self, struct: Struct, rules: str = "cdr"):
        self.struct = struct
        self.rules = rules
        self.leaves, self.payload_size = compute_layout(struct, rules)
        self._header = HEADER_SIZE if rules == "cdr" else 0
        total = self._header + self.payload_size
        self.size = (total + 3) // 4 * 4 if rules == "cdr" else total
        self._buf = np.zeros(self.size, dtype=np.uint8)
        if rules == "cdr":
            self._buf[:HEADER_SIZE] = np.frombuffer(HEADER, dtype=np.uint8)
        # Writable views into the scratch buffer: one view shaped like the field when its elements
        # are equally spaced, else one (n, count) view per run of equal spacing.
        self._single = []   # (path, view, is_scalar)
        self._multi = []    # (path, shape, n_elements, count, [(first, n, view)])
        for leaf in self.leaves:
            runs = _runs(leaf.offsets)
            item = leaf.dtype.itemsize
            if len(runs) == 1:
                _, n, start, stride = runs[0]
                shape, strides = [], []
                if n > 1:
                    shape.append(n)
                    strides.append(stride)
                if leaf.count > 1:
                    shape.append(leaf.count)
                    strides.append(item)
                view = np.ndarray(tuple(shape), dtype=leaf.dtype, buffer=self._buf.data,
                                  offset=self._header + start, strides=tuple(strides))
                self._single.append((leaf.path, view, not leaf.shape))
            else:
                views = [(first, n, np.ndarray((n, leaf.count), dtype=leaf.dtype, buffer=self._buf.data,
                                               offset=self._header + start, strides=(stride or item, item)))
                         for first, n, start, stride in runs]
                self._multi.append((leaf.path, leaf.shape, len(leaf.offsets), leaf.count, views))

    def new_message(self) -> dict:
        """A message with every field zero."""
        return {leaf.path: (np.zeros(leaf.shape, dtype=leaf.dtype) if leaf.shape else 0)
                for leaf in self.leaves}

    def encode(self, msg: dict) -> bytes:
        """The sample bytes of `msg` (missing fields are zero). Values must fit their types:
        NaN or out-of-range values are the caller's to prevent."""
        get = msg.get
        for path, view, _ in self._single:
            view[...] = get(path, 0)
        for path, _, n_elements, count, views in self._multi:
            value = get(path, 0)
            arr = np.reshape(value, (n_elements, count)) if np.ndim(value) else None
            for first, n, view in views:
                view[...] = value if arr is None else arr[first:first + n]
        return self._buf.tobytes()

    def view(self, path: str) -> np.ndarray:
        """The scratch buffer's writable view of one field (a field whose elements are equally spaced):
        writing it changes what `sample()` returns, and `load` fills it. For code that builds or reads
        the same message every tick without a dict (df_go2.frames)."""
        for p, view, _ in self._single:
            if p == path:
                return view
        raise KeyError(f"{self.struct.name} has no evenly spaced field {path!r}")

    def field_reader(self, path: str):
        """A function giving the scratch buffer's value of one field, evenly spaced or not (a copy
        for the latter): what `decode` would give for it, after `load`, without decoding the rest.
        Resolved once, for code that reads the same field every tick."""
        for p, view, _ in self._single:
            if p == path:
                return lambda: view
        for p, shape, _, _, views in self._multi:
            if p == path:
                parts = [v for _, _, v in views]
                return lambda: np.concatenate(parts).reshape(shape)
        raise KeyError(f"{self.struct.name} has no field {path!r}")

    def sample(self) -> bytes:
        """The sample bytes of the scratch buffer as it is now."""
        return self._buf.tobytes()

    def buffer(self) -> np.ndarray:
        """The scratch buffer itself (uint8): header (for "cdr"), payload and padding."""
        return self._buf

    def load(self, data) -> None:
        """Copy a sample into the scratch buffer (its field views then hold its values); raises
        DecodeError on a wrong header or a short sample."""
        data = memoryview(data).cast("B")
        self._check(data)
        need = self._header + self.payload_size
        self._buf[:need] = np.frombuffer(data, dtype=np.uint8, count=need)

    def decode(self, data) -> dict:
        """The message in a sample; raises DecodeError on a wrong header or a short sample."""
        self.load(data)
        msg = {}
        for path, view, is_scalar in self._single:
            msg[path] = view.item() if is_scalar else view.copy()
        for path, shape, _, _, views in self._multi:
            msg[path] = np.concatenate([v for _, _, v in views]).reshape(shape)
        return msg

    def _check(self, data) -> None:
        if self.rules == "cdr":
            if len(data) < HEADER_SIZE:
                raise DecodeError(f"{self.struct.name}: {len(data)} bytes is shorter than a CDR header")
            ident = bytes(data[:2])
            if ident in CDR_BE_IDS:
                raise DecodeError(f"{self.struct.name}: big-endian CDR is not supported (the Go2 is little-endian)")
            if ident not in (CDR_LE, CDR2_LE):
                raise DecodeError(f"{self.struct.name}: unknown encapsulation {ident.hex()}")
        need = self._header + self.payload_size
        if len(data) < need:
            raise DecodeError(f"{self.struct.name}: sample has {len(data)} bytes, needs {need}")


def low_cmd_codec(rules: str = "cdr") -> Codec:
    return Codec(LOW_CMD, rules)


def low_state_codec(rules: str = "cdr") -> Codec:
    return Codec(LOW_STATE, rules)
