"""Suite-wide guard: DDS stays on loopback and in a domain of this run's own."""
import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# Outside CI (which sets its own), pick a domain from the process id so parallel runs stay apart.
os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
os.environ.setdefault("PYTHONUNBUFFERED", "1")
