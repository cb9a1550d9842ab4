"""node_support's high-rate input path over real DDS (loopback, this run's domain): a
PolledSubscription is never served by an executor and hands over the newest message or each in
order; an InputLoop delivers every message of its inputs in order, runs its `every` callbacks,
serves the node's timers through its executor, and stops when the context shuts down. And
DiagnosticsReporter.is_news: a figure that changes is no news, a new wording is, at most every
min_interval unless the level rises."""

import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from df_common.node_support import InputLoop, PolledSubscription  # noqa: E402


def _wait_matched(pub, timeout=10.0):
    end = time.monotonic() + timeout
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.01)
    assert pub.get_subscription_count() >= 1, "subscription never matched"


@pytest.fixture
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.dds
@pytest.mark.timeout(60)
def test_polled_subscription_is_left_to_its_owner_and_takes_in_order_or_the_newest(context):
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Int32

    node = rclpy.create_node("polled_subscription_test", context=context)
    pub = node.create_publisher(Int32, "/polled_test", 50)
    ordered = PolledSubscription(node, Int32, "/polled_test", 50)
    newest = PolledSubscription(node, Int32, "/polled_test", 50)
    _wait_matched(pub)
    for i in range(20):
        pub.publish(Int32(data=i))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    for _ in range(20):                      # an executor spinning beside them takes nothing of theirs
        executor.spin_once(timeout_sec=0.01)
    end = time.monotonic() + 5.0
    got = []
    while len(got) < 20 and time.monotonic() < end:
        msg = ordered.take()
        if msg is None:
            time.sleep(0.005)
        else:
            got.append(msg.data)
    assert got == list(range(20))
    assert ordered.take() is None
    latest = newest.take_latest()
    assert latest is not None and latest[0].data == 19, "take_latest hands over the newest message"
    assert abs(latest[1] - time.time_ns()) < 5e9, "received_ns is the reception time on the system clock"
    assert newest.take_latest() is None, "older messages went with the newest"
    executor.shutdown(timeout_sec=0.0)
    node.destroy_node()


@pytest.mark.dds
@pytest.mark.timeout(60)
def test_input_loop_delivers_in_order_runs_every_and_serves_the_executor(context):
    from std_msgs.msg import Int32

    node = rclpy.create_node("input_loop_test", context=context)
    source = rclpy.create_node("input_loop_source", context=context)
    received, periodic, timer_calls = [], [], []
    loop = InputLoop(node, service_period=0.02)
    loop.subscribe(Int32, "/loop_test", lambda msg: received.append(msg.data), 100)
    loop.every(0.01, lambda: periodic.append(time.monotonic()))
    node.create_timer(0.05, lambda: timer_calls.append(1))
    pub = source.create_publisher(Int32, "/loop_test", 100)
    errors = []

    def spin():
        try:
            loop.spin()
        except Exception as e:              # reported by the test, not lost in the thread
            errors.append(e)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    try:
        _wait_matched(pub)
        for i in range(200):
            pub.publish(Int32(data=i))
            time.sleep(0.001)
        end = time.monotonic() + 5.0
        while len(received) < 200 and time.monotonic() < end:
            time.sleep(0.01)
        time.sleep(0.3)
    finally:
        rclpy.try_shutdown(context=context)  # the loop ends with its context
        thread.join(timeout=5.0)
    assert not thread.is_alive(), "InputLoop.spin did not return after the context shut down"
    assert not errors, errors
    assert received == list(range(200)), "every message, in order"
    span = periodic[-1] - periodic[0]
    assert len(periodic) >= 0.5 * span / 0.01, f"every(0.01) ran {len(periodic)} times in {span:.2f} s"
    assert len(timer_calls) >= 3, "the node's own timer is served by the loop's executor"


@pytest.mark.dds
@pytest.mark.timeout(30)
def test_diagnostics_news_is_a_new_level_or_wording_not_a_new_figure(context):
    from df_common.node_support import ERROR, OK, WARN, DiagnosticsReporter

    node = rclpy.create_node("diagnostics_news_test", context=context)
    reporter = DiagnosticsReporter(node, "news test", min_interval=0.2)
    assert reporter.is_news(OK, "walking")
    reporter.report(OK, "walking")
    assert not reporter.is_news(OK, "walking")
    reporter.report(WARN, "forces are 0.06 s old")
    assert not reporter.is_news(WARN, "forces are 0.07 s old"), "only a figure changed"
    assert not reporter.is_news(OK, "walking"), "a new wording within min_interval waits for the periodic report"
    assert reporter.is_news(ERROR, "damping"), "a higher level is news at once"
    time.sleep(0.25)
    assert reporter.is_news(OK, "walking"), "after min_interval a new wording is news"
    node.destroy_node()
