"""recorder_node: records every stack topic to one rosbag2 MCAP bag per run (bag_writer.py), with the
trial's metadata inside. Subscriptions are raw (the CDR bytes go to the file without being
deserialized), reliable, keep-last `queue_depth`; the topic channel is created on its first message
with the QoS its publishers offer, as `ros2 bag record` does. SIGINT or SIGTERM closes the bag
(summary, metadata.yaml) before the process exits."""

import importlib
import json
from functools import partial

import rclpy.logging
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from df_bringup.bag_writer import BagWriter, OfferedQos, ThreadedBagWriter
from df_bringup.msg_definitions import MessageDefinitions
from df_bringup.recording import RecorderParameters, resolve_bag_dir, trial_metadata
from df_common.node_support import OK, WARN, DiagnosticsReporter, declare_dataclass_parameters, log_parameters
from df_common.node_support import run_node


def message_class(type_name: str):
    """The Python class of "pkg/msg/Type"; ValueError naming the type when it is not installed."""
    pkg, ns, name = type_name.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.{ns}"), name)
    except (ImportError, AttributeError) as e:
        raise ValueError(f"topics: message type {type_name} is not importable ({e}); "
                         "source scripts/env.sh") from None


def _duration(d):
    return divmod(int(d.nanoseconds), 1_000_000_000)


def _policy(p, allowed):
    name = getattr(p, "name", str(p)).lower()
    return name if name in allowed else "unknown"


def offered_qos(profile: QoSProfile) -> OfferedQos:
    """A publisher's QoS, as the graph reports it, in rosbag2's terms."""
    from df_bringup.bag_writer import DURABILITY, HISTORY, LIVELINESS, RELIABILITY
    return OfferedQos(
        history=_policy(profile.history, HISTORY), depth=int(profile.depth),
        reliability=_policy(profile.reliability, RELIABILITY),
        durability=_policy(profile.durability, DURABILITY),
        deadline=_duration(profile.deadline), lifespan=_duration(profile.lifespan),
        liveliness=_policy(profile.liveliness, LIVELINESS),
        liveliness_lease_duration=_duration(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


class RecorderNode(Node):
    def __init__(self):
        import os
        if os.environ.get("DF_EXP_NOPARAM"):
            super().__init__("recorder_node", start_parameter_services=False)
        else:
            super().__init__("recorder_node")
        self.params = declare_dataclass_parameters(self, RecorderParameters())
        log_parameters(self)
        specs = self.params.topic_specs()
        classes = {s.name: message_class(s.type) for s in specs}
        definitions = MessageDefinitions()
        for s in specs:  # a type without a .msg definition fails here, not at its first message
            definitions.full_text(s.type)
        bag_dir = resolve_bag_dir(self.params)
        writer = BagWriter(bag_dir, definitions=definitions, compression=self.params.compression,
                           trial_metadata=trial_metadata(self.params, bag_dir))
        self.writer = ThreadedBagWriter(writer) if self.params.writer_thread else writer
        self._types = {s.name: s.type for s in specs}
        self._added = set()
        self._counts = dict.fromkeys(self._types, 0)
        self._gaps = dict.fromkeys(self._types, 0)
        self._last_seq = {}
        self._clock = self.get_clock()
        self._diagnostics = DiagnosticsReporter(self, "recorder")
        self._subs = []
        for s in specs:
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.params.queue_depth,
                             reliability=ReliabilityPolicy.RELIABLE if s.reliability == "reliable"
                             else ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL if s.durability == "transient_local"
                             else DurabilityPolicy.VOLATILE)
            import os
            cb = self._on_message_batch if os.environ.get("DF_EXP_BATCH") else self._on_message
            self._subs.append(self.create_subscription(classes[s.name], s.name, partial(cb, s.name),
                                                       qos, raw=True))
        self._sub_by_topic = {s.topic_name: s for s in self._subs}
        self._timer = self.create_timer(self.params.status_period, self._report)
        self.get_logger().info(f"recording {len(specs)} topics to {bag_dir}")

    def _on_message_batch(self, topic, data, info):
        self._on_message(topic, data, info)
        sub = self._sub_by_topic[topic]
        for _ in range(self.params.queue_depth):
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, True)
            if taken is None:
                break
            self._on_message(topic, *taken)

    def _on_message(self, topic, data, info):
        if topic not in self._added:
            try:
                offers = [offered_qos(e.qos_profile) for e in self.get_publishers_info_by_topic(topic)]
            except Exception:  # taken at shutdown, the graph is gone: record without offers
                offers = []
            self.writer.add_topic(topic, self._types[topic], offers)
            self._added.add(topic)
        self.writer.write(topic, data, self._clock.now().nanoseconds, info.get("source_timestamp"))
        self._counts[topic] += 1
        # A gap in the publisher's sequence numbers is a message lost before this callback (the
        # subscription queue overflowed). Meaningful where a topic has one publisher (_report).
        seq = info.get("publication_sequence_number")
        last = self._last_seq.get(topic)
        if seq is not None and last is not None and seq > last + 1:
            self._gaps[topic] += seq - last - 1
        self._last_seq[topic] = seq

    def lost_messages(self) -> dict:
        """Messages missing from the publishers' sequence, on topics with a single publisher."""
        for sub in self._subs:
            if sub.get_publisher_count() > 1:
                self._gaps[sub.topic_name] = 0  # several publishers interleave their sequences
        return {t: n for t, n in self._gaps.items() if n}

    def _report(self):
        backlog = getattr(self.writer, "backlog", 0)
        lost = self.lost_messages()
        values = {t: n for t, n in self._counts.items() if n}
        values.update({f"lost {t}": n for t, n in lost.items()})
        values["writer_backlog"] = backlog
        values["bag_dir"] = str(self.writer.bag_dir)
        if lost:
            self._diagnostics.report(
                WARN, f"lost messages on {', '.join(sorted(lost))} before recording them: "
                      "the recorder does not keep up (raise queue_depth, or record fewer topics)", values)
        elif backlog > 10 * self.params.queue_depth:
            self._diagnostics.report(WARN, f"bag writer is {backlog} messages behind", values)
        else:
            self._diagnostics.report(OK, "recording", values)

    def _drain(self) -> int:
        """Take what the subscriptions still hold (received by DDS, not yet called back): after
        SIGINT the executor has stopped, but the messages acknowledged to publishers are there."""
        drained = 0
        for sub in self._subs:
            topic = sub.topic_name
            while True:
                try:
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, sub.raw)
                except Exception:  # destroyed or no longer takeable: nothing more to get
                    break
                if taken is None:
                    break
                self._on_message(topic, *taken)
                drained += 1
        return drained

    def close(self):
        """Drain the subscriptions and finish the bag; run_node calls this on SIGINT/SIGTERM
        before destroying the node (the context is already shut down: log without /rosout)."""
        drained = self._drain()
        try:
            lost = self.lost_messages()
        except Exception:  # the graph is gone with the context: keep what was counted
            lost = {t: n for t, n in self._gaps.items() if n}
        self.writer.set_custom_data("df_recorder", json.dumps({"lost_messages": lost, "taken_at_shutdown": drained}))
        summary = self.writer.close()
        counts = ", ".join(f"{t} {n}" for t, n in summary.topic_message_counts.items())
        rclpy.logging.get_logger("df_bringup.recorder").info(
            f"bag closed: {summary.bag_dir} ({summary.message_count} messages, {drained} taken at shutdown: {counts})")


def main(args=None):
    return run_node(RecorderNode, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
