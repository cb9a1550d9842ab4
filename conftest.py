"""Suite-wide guard: DDS stays on loopback and in a domain of this run's own."""
import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# CI sets a domain of its own (.ci/run); elsewhere each test run takes one from its process id, so
# runs side by side on one machine (scripts/env.sh's default 42 included) stay apart.
if not os.environ.get("CI"):
    os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 100)
os.environ.setdefault("ROS_DOMAIN_ID", "77")
os.environ.setdefault("PYTHONUNBUFFERED", "1")
