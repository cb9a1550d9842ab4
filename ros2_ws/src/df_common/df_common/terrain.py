"""The one loader of `maps/*.yaml` terrain files (format in docs/maps.md), used by df_sim to build
the simulated world and by df_planner to plan footholds on the same surfaces.

A map is a floor plane plus axis-aligned boxes (platforms, beams) that stand on it; each box's top
face is a walkable surface. On beam maps the floor is not walkable: touching it is a fall.
"""

import math
from dataclasses import dataclass
from pathlib import Path

import yaml

FORMAT = "df_map/1"
SURFACE_KINDS = ("platform", "beam", "step")


class MapError(ValueError):
    """A terrain file that cannot be used, with the file and the reason in the message."""


@dataclass(frozen=True)
class Box:
    name: str
    kind: str
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    top: float          # z of the walkable top face [m]

    def contains_xy(self, x: float, y: float, margin: float = 0.0) -> bool:
        return (self.x_min + margin <= x <= self.x_max - margin
                and self.y_min + margin <= y <= self.y_max - margin)

    @property
    def width(self) -> float:
        return self.y_max - self.y_min

    @property
    def length(self) -> float:
        return self.x_max - self.x_min


@dataclass(frozen=True)
class StartPose:
    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class TerrainMap:
    name: str
    floor_height: float
    floor_walkable: bool
    boxes: tuple
    start: StartPose
    goal_x: float
    source: str = ""

    def surface_height(self, x: float, y: float):
        """Height of the walkable surface under (x, y), or None where there is none."""
        tops = [b.top for b in self.boxes if b.contains_xy(x, y)]
        if tops:
            return max(tops)
        return self.floor_height if self.floor_walkable else None

    def ground_height(self, x: float, y: float) -> float:
        """Height of whatever is under (x, y): a box top or the floor."""
        tops = [b.top for b in self.boxes if b.contains_xy(x, y)]
        return max(tops) if tops else self.floor_height

    def beams(self):
        return tuple(b for b in self.boxes if b.kind == "beam")

    @property
    def beam_width(self):
        beams = self.beams()
        return min(b.width for b in beams) if beams else None


def _number(value, what, where):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MapError(f"{where}: {what} must be a finite number, got {value!r}")
    return float(value)


def _interval(value, what, where):
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise MapError(f"{where}: {what} must be [min, max], got {value!r}")
    lo, hi = (_number(v, what, where) for v in value)
    if not hi > lo:
        raise MapError(f"{where}: {what} must have max > min (a positive extent), got {value!r}")
    return lo, hi


def parse_map(data, source: str = "<map>") -> TerrainMap:
    """Validate a map already read from YAML; raises MapError naming what is wrong."""
    if not isinstance(data, dict):
        raise MapError(f"{source}: a map is a YAML mapping, got {type(data).__name__}")
    if data.get("format") != FORMAT:
        raise MapError(f"{source}: 'format' must be '{FORMAT}', got {data.get('format')!r}")
    floor = data.get("floor", {})
    if not isinstance(floor, dict):
        raise MapError(f"{source}: 'floor' must be a mapping")
    floor_height = _number(floor.get("height", 0.0), "floor.height", source)
    floor_walkable = bool(floor.get("walkable", True))
    boxes = []
    for i, s in enumerate(data.get("surfaces") or []):
        where = f"{source}: surfaces[{i}]"
        if not isinstance(s, dict):
            raise MapError(f"{where} must be a mapping")
        kind = s.get("kind", "platform")
        if kind not in SURFACE_KINDS:
            raise MapError(f"{where}: kind must be one of {SURFACE_KINDS}, got {kind!r}")
        x_min, x_max = _interval(s.get("x"), "x", where)
        y_min, y_max = _interval(s.get("y"), "y", where)
        top = _number(s.get("top"), "top", where)
        if top <= floor_height:
            raise MapError(f"{where}: top {top} must be above the floor ({floor_height})")
        boxes.append(Box(str(s.get("name", f"surface_{i}")), kind, x_min, x_max, y_min, y_max, top))
    if not floor_walkable and not boxes:
        raise MapError(f"{source}: a map with a non-walkable floor needs at least one surface")
    start = data.get("start")
    if not isinstance(start, dict):
        raise MapError(f"{source}: 'start' (x, y, yaw) is required")
    start_pose = StartPose(_number(start.get("x", 0.0), "start.x", source),
                           _number(start.get("y", 0.0), "start.y", source),
                           _number(start.get("yaw", 0.0), "start.yaw", source))
    goal = data.get("goal")
    if not isinstance(goal, dict):
        raise MapError(f"{source}: 'goal' (x) is required")
    goal_x = _number(goal.get("x"), "goal.x", source)
    tm = TerrainMap(str(data.get("name", Path(source).stem)), floor_height, floor_walkable,
                    tuple(boxes), start_pose, goal_x, source)
    if tm.surface_height(start_pose.x, start_pose.y) is None:
        raise MapError(f"{source}: the start ({start_pose.x}, {start_pose.y}) is not on a walkable surface")
    return tm


def load_map(path) -> TerrainMap:
    path = resolve_map_path(path)
    if not path.is_file():
        raise MapError(f"map file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise MapError(f"{path}: not valid YAML: {e}") from e
    return parse_map(data, str(path))


def beam_map_data(width: float, length: float = 3.0, top: float = 0.3,
                  platform_length: float = 1.2, platform_width: float = 1.0) -> dict:
    """The map data of a standard beam scene: start platform, beam, end platform (docs/maps.md)."""
    width = _number(width, "beam width", "beam_map_data")
    if width <= 0:
        raise MapError(f"beam width must be positive, got {width}")
    return {
        "format": FORMAT,
        "name": f"beam_{width:.2f}",
        "floor": {"height": 0.0, "walkable": False},
        "surfaces": [
            {"name": "start_platform", "kind": "platform", "x": [-platform_length, 0.0],
             "y": [-platform_width / 2, platform_width / 2], "top": top},
            {"name": "beam", "kind": "beam", "x": [0.0, length], "y": [-width / 2, width / 2], "top": top},
            {"name": "end_platform", "kind": "platform", "x": [length, length + platform_length],
             "y": [-platform_width / 2, platform_width / 2], "top": top},
        ],
        "start": {"x": -0.6, "y": 0.0, "yaw": 0.0},
        "goal": {"x": length + 0.35},
    }


def resolve_map_path(path) -> Path:
    """A map path as the user gave it: absolute, or relative to the working directory, to $DF_ROOT
    (set by scripts/env.sh) or to this source tree's root, so `ros2 run` works from anywhere."""
    import os

    p = Path(path).expanduser()
    if p.is_absolute():
        return p
    roots = [Path.cwd()]
    if os.environ.get("DF_ROOT"):
        roots.append(Path(os.environ["DF_ROOT"]))
    here = Path(__file__).resolve()
    if len(here.parents) > 4:
        roots.append(here.parents[4])      # <root>/ros2_ws/src/df_common/df_common/terrain.py
    for root in roots:
        if (root / p).is_file():
            return root / p
    return p
