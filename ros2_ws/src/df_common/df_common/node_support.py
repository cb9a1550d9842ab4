"""What every df-stack node does the same way: parameters declared from a core's parameter
dataclass, printed once at start-up, diagnostics reported once per change, and a main() that
stops cleanly on SIGINT. Imports rclpy; the cores never import this module."""

import dataclasses
import re
import sys

import numpy as np


def declare_dataclass_parameters(node, defaults, prefix: str = ""):
    """Declare one ROS parameter per field of `defaults` (a dataclass instance), defaults taken from
    it (the YAML in config/ overrides them), and return a new instance holding the values read."""
    values = {}
    for f in dataclasses.fields(defaults):
        default = getattr(defaults, f.name)
        if dataclasses.is_dataclass(default):
            values[f.name] = declare_dataclass_parameters(node, default, prefix + f.name + ".")
            continue
        if isinstance(default, np.ndarray):
            default = default.astype(float).tolist()
        elif isinstance(default, tuple):
            default = list(default)
        param = node.declare_parameter(prefix + f.name, default)
        value = param.value
        if isinstance(getattr(defaults, f.name), np.ndarray):
            value = np.asarray(value, dtype=float)
        elif isinstance(getattr(defaults, f.name), tuple):
            value = tuple(value)
        elif isinstance(getattr(defaults, f.name), float) and isinstance(value, int):
            value = float(value)
        values[f.name] = value
    return dataclasses.replace(defaults, **values)


def log_parameters(node):
    """One line per parameter at start-up, so a log shows what a node ran with."""
    names = sorted(node._parameters.keys())
    lines = [f"  {n}: {node.get_parameter(n).value}" for n in names]
    node.get_logger().info("parameters:\n" + "\n".join(lines))


OK, WARN, ERROR = 0, 1, 2
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


class DiagnosticsReporter:
    """Publishes diagnostic_msgs/DiagnosticArray on /diagnostics and logs a status only when its
    level or message changes."""

    def __init__(self, node, name: str):
        from diagnostic_msgs.msg import DiagnosticArray

        self._node = node
        self._name = name
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._last = None

    def report(self, level: int, message: str, values=None, stamp=None):
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        # Numbers change every tick ("forces are 0.07 s old"): log when the level or the wording
        # changes, not every time a figure in it does.
        key = (level, _NUMBER.sub("#", message))
        if key != self._last:
            # rclpy binds a logging call site to one severity, so each level has its own line.
            log = self._node.get_logger()
            if level == OK:
                log.info(message)
            elif level == WARN:
                log.warning(message)
            else:
                log.error(message)
            self._last = key
        status = DiagnosticStatus(level=bytes([level]), name=self._name, message=message,
                                  hardware_id="go2")
        status.values = [KeyValue(key=str(k), value=str(v)) for k, v in (values or {}).items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = stamp if stamp is not None else self._node.get_clock().now().to_msg()
        self._pub.publish(arr)



def run_node(node_factory, args=None, run=None) -> int:
    """rclpy main loop for one node: build it, run it (`rclpy.spin`, or `run(node)` for a node that
    drives its own loop) until SIGINT or shutdown, clean up, and return an exit code: 0 after SIGINT
    (also one that comes while the node is still starting), 1 when it refused to start with a clear
    error (bad parameters or map)."""
    import rclpy
    from rclpy.exceptions import InvalidParameterTypeException, ParameterException
    from rclpy.executors import ExternalShutdownException

    rclpy.init(args=args if args is not None else sys.argv)
    node = None
    code = 0
    try:
        node = node_factory()
        if run is None:
            rclpy.spin(node)
        else:
            run(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException, InvalidParameterTypeException) as e:
        print(f"[error] {e}", file=sys.stderr, flush=True)
        code = 1
    except Exception:
        # A SIGINT that shut the context down while the node was being built, or that a node's own
        # signal handling (`stopping`) turned into an exception inside an rclpy call: a clean stop.
        if rclpy.ok() and not getattr(node, "stopping", False):
            raise
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return code
