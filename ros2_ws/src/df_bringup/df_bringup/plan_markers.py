"""What the stack intends, as marker geometry for RViz and Foxglove: planned footholds (green where a
traversable cell was found, red where not), each leg's swing path (sampled with the same
df_common.swing.swing_point the driver follows), the feet coloured by their planned contact state,
the MPC's first-step ground-reaction forces as arrows from the feet, and the terrain boxes of the
map. ROS-free: MarkerSpec lists; plan_markers_node turns them into visualization_msgs/MarkerArray.
Nothing non-finite is ever emitted: a foothold, path or force with a NaN is left out."""

import math
from dataclasses import dataclass, field

import numpy as np

from df_common.conventions import LEG_NAMES, NUM_LEGS
from df_common.swing import swing_point
from df_common.validation import all_finite

SPHERE, CUBE, ARROW, LINE_STRIP = "sphere", "cube", "arrow", "line_strip"


@dataclass
class MarkerSpec:
    """One marker: `kind` is one of SPHERE, CUBE, ARROW (from points[0] to points[1]), LINE_STRIP."""
    ns: str
    id: int
    kind: str
    position: tuple = (0.0, 0.0, 0.0)
    scale: tuple = (1.0, 1.0, 1.0)      # sphere/cube: size; arrow: shaft d, head d, head length; line: width
    color: tuple = (1.0, 1.0, 1.0, 1.0)  # r, g, b, a in [0, 1]
    points: list = field(default_factory=list)
    text: str = ""                       # a label for tools that show it (Marker.text)


def _rgba(value, name):
    c = tuple(float(v) for v in value)
    if len(c) != 4 or not all(math.isfinite(v) and 0.0 <= v <= 1.0 for v in c):
        raise ValueError(f"{name} must be 4 numbers r, g, b, a in [0, 1], got {value!r}")
    return c


@dataclass
class PlanMarkerParameters:
    rate: float = 20.0                  # [Hz] publication rate of /plan_markers
    frame_id: str = "odom"
    max_plan_age: float = 1.0           # [s] wall time without a new plan after which plan markers go
    foothold_diameter: float = 0.04     # [m]
    foot_diameter: float = 0.035        # [m]
    swing_samples: int = 16             # points per swing path
    line_width: float = 0.008           # [m]
    force_scale: float = 0.004          # [m/N] arrow length per newton (100 N: 0.4 m)
    arrow_shaft_diameter: float = 0.012  # [m]
    floor_margin: float = 0.5           # [m] the floor is drawn this far around the boxes
    valid_color: tuple = (0.1, 0.8, 0.2, 0.9)
    invalid_color: tuple = (0.9, 0.1, 0.1, 0.9)
    stance_color: tuple = (0.15, 0.35, 0.95, 1.0)
    swing_color: tuple = (1.0, 0.6, 0.0, 1.0)
    path_color: tuple = (1.0, 0.85, 0.2, 0.9)
    force_color: tuple = (0.8, 0.1, 0.8, 0.9)
    beam_color: tuple = (0.55, 0.4, 0.25, 1.0)
    platform_color: tuple = (0.6, 0.6, 0.6, 1.0)
    floor_color: tuple = (0.6, 0.15, 0.15, 0.25)  # a floor that is not walkable (touching it is a fall)

    def __post_init__(self):
        for name, lo, hi in (("rate", 0.5, 200.0), ("max_plan_age", 0.01, 60.0), ("foothold_diameter", 1e-3, 1.0),
                             ("foot_diameter", 1e-3, 1.0), ("line_width", 1e-4, 0.5), ("force_scale", 0.0, 1.0),
                             ("arrow_shaft_diameter", 1e-4, 0.5), ("floor_margin", 0.0, 100.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not lo <= v <= hi:
                raise ValueError(f"{name} must be within [{lo}, {hi}], got {v!r}")
        if not (isinstance(self.swing_samples, int) and 2 <= self.swing_samples <= 200):
            raise ValueError(f"swing_samples must be an integer in [2, 200], got {self.swing_samples!r}")
        if not self.frame_id:
            raise ValueError("frame_id must not be empty")
        for name in ("valid_color", "invalid_color", "stance_color", "swing_color", "path_color", "force_color",
                     "beam_color", "platform_color", "floor_color"):
            setattr(self, name, _rgba(getattr(self, name), name))


def _xyz(p):
    return tuple(float(v) for v in p)


class PlanMarkers:
    """Built once from its parameters; terrain() for a map, plan() for a plan and MPC solution."""

    def __init__(self, params: PlanMarkerParameters = None):
        self.params = params or PlanMarkerParameters()

    def terrain(self, terrain_map) -> list:
        """One cube per box of a df_common.terrain.TerrainMap, from the floor up to its top, and a
        thin slab for the floor (coloured as a hazard when it is not walkable)."""
        p = self.params
        specs = []
        floor = terrain_map.floor_height
        for i, b in enumerate(terrain_map.boxes):
            color = p.beam_color if b.kind == "beam" else p.platform_color
            specs.append(MarkerSpec("terrain", i, CUBE,
                                    ((b.x_min + b.x_max) / 2, (b.y_min + b.y_max) / 2, (floor + b.top) / 2),
                                    (b.length, b.width, b.top - floor), color, text=b.name))
        if terrain_map.boxes:
            x0 = min(b.x_min for b in terrain_map.boxes) - p.floor_margin
            x1 = max(b.x_max for b in terrain_map.boxes) + p.floor_margin
            y0 = min(b.y_min for b in terrain_map.boxes) - p.floor_margin
            y1 = max(b.y_max for b in terrain_map.boxes) + p.floor_margin
            color = p.platform_color[:3] + (0.3,) if terrain_map.floor_walkable else p.floor_color
            specs.append(MarkerSpec("floor", 0, CUBE, ((x0 + x1) / 2, (y0 + y1) / 2, floor - 0.005),
                                    (x1 - x0, y1 - y0, 0.01), color, text="floor"))
        return specs

    def plan(self, plan, solution=None) -> list:
        """Markers of a df_common.types.Plan at its own time t0, and of the first-step forces of a
        df_common.types.MpcSolution (None: no arrows)."""
        p = self.params
        specs = []
        t = plan.t0
        contact_now = np.asarray(plan.contact, dtype=bool)[0] if plan.horizon else np.ones(NUM_LEGS, bool)
        feet = {}
        for leg in range(NUM_LEGS):
            name = LEG_NAMES[leg]
            p0, p1 = plan.liftoff_position[leg], plan.foothold[leg]
            t0, t1 = plan.liftoff_time[leg], plan.touchdown_time[leg]
            if all_finite(p1):
                valid = bool(plan.foothold_valid[leg])
                specs.append(MarkerSpec("footholds", leg, SPHERE, _xyz(p1), (p.foothold_diameter,) * 3,
                                        p.valid_color if valid else p.invalid_color,
                                        text=f"{name} foothold" + ("" if valid else " (invalid)")))
            swing_ok = all_finite(p0, p1, [t0, t1, plan.swing_apex_height]) and t1 > t0
            if swing_ok:
                times = np.linspace(t0, t1, p.swing_samples)
                path = [_xyz(swing_point(p0, p1, plan.swing_apex_height, t0, t1, s)[0]) for s in times]
                specs.append(MarkerSpec("swing_paths", leg, LINE_STRIP, scale=(p.line_width, 0.0, 0.0),
                                        color=p.path_color, points=path, text=f"{name} swing"))
            # Where the foot is at t0: on its stance position, or along the swing it is in.
            if contact_now[leg] or not swing_ok:
                foot = plan.foot_positions[0][leg] if plan.horizon else p0
            else:
                foot = swing_point(p0, p1, plan.swing_apex_height, t0, t1, t)[0]
            if all_finite(foot):
                feet[leg] = np.asarray(foot, dtype=float)
                specs.append(MarkerSpec("feet", leg, SPHERE, _xyz(foot), (p.foot_diameter,) * 3,
                                        p.stance_color if contact_now[leg] else p.swing_color,
                                        text=f"{name} {'stance' if contact_now[leg] else 'swing'}"))
        if solution is not None and np.asarray(solution.forces).size >= 3 * NUM_LEGS:
            forces = np.asarray(solution.forces, dtype=float)[0].reshape(NUM_LEGS, 3)
            for leg, foot in feet.items():
                f = forces[leg]
                if not all_finite(f) or not contact_now[leg] or np.linalg.norm(f) * p.force_scale < 1e-4:
                    continue
                specs.append(MarkerSpec("forces", leg, ARROW,
                                        scale=(p.arrow_shaft_diameter, 2 * p.arrow_shaft_diameter,
                                               3 * p.arrow_shaft_diameter),
                                        color=p.force_color, points=[_xyz(foot), _xyz(foot + p.force_scale * f)],
                                        text=f"{LEG_NAMES[leg]} {np.linalg.norm(f):.0f} N"))
        return specs
