"""Where a swinging foot lands.

1. Nominal: the hip at touchdown on the body reference (the x of the hip joint, the y of the foot at
   the SRDF standing pose, rotated by the reference yaw), plus v_ref T_stance / 2 (which puts the
   foot under the hip at mid-stance), plus the capture-point / Raibert feedback k (v - v_cmd)
   (measured minus commanded world velocity, now).
2. On or near a beam (df_planner.beams weight w): the lateral target blends to axis +- the beam
   stance half-width (+ the lateral feedback), and over the beam itself it is clipped to what the
   beam allows, [y_min + r + margin, y_max - r - margin]. The beam stance half-width is as wide as
   the beam allows less beam_stance_margin, never wider than the nominal stance nor narrower than
   stance_width_on_beam (which a narrower beam's clip then narrows further): 0.05 m on the 0.15 m
   beam (docs/conventions.md), the nominal stance on a wide one.
3. Reach: the target is kept within reach_radius of the hip at mid-stance.
4. Terrain: if the foot does not fit there (df_planner.terrain_raster clearance < foot radius), it
   is projected onto the nearest safe point within reach, near-ties going to the previous plan's
   foothold for the same swing. If there is none the foothold is flagged invalid and placed at the
   previous foothold of that swing if it is still safe, else at the nearest safe point within twice
   the reach, else at the lift-off position: never off the surface while a safe point is near.

Steps 2-4 count as clipping when they move the foothold by more than 1 mm.
Plain floats inside (this runs several times per planning tick).
"""

import math
from dataclasses import dataclass

from df_planner.beams import BeamGeometry
from df_common.go2_kinematics import StandingGeometry
from df_planner.parameters import PlannerParameters
from df_planner.terrain_raster import TerrainRaster

CLIP_TOLERANCE = 1e-3   # [m]


@dataclass
class Foothold:
    position: tuple          # (x, y, z) foot frame (sphere centre) at touchdown, world [m]
    valid: bool              # a safe point within the leg's reach was found
    clipped: bool            # moved from the nominal target by the beam, reach or terrain
    note: str = ""


@dataclass
class FootholdTarget:
    aim: tuple               # (x, y) after steps 1-2
    reach_centre: tuple      # (x, y) the hip at mid-stance
    beam_clipped: bool       # step 2's clip to the beam moved it


class FootholdPlanner:
    def __init__(self, raster: TerrainRaster, beams: BeamGeometry, geometry: StandingGeometry,
                 params: PlannerParameters):
        self.raster = raster
        self.beams = beams
        self.geometry = geometry
        self.params = params
        self._offsets = [(float(x), float(y)) for x, y in geometry.nominal_foot_offsets]
        self._side = [1.0 if y > 0 else -1.0 for _, y in self._offsets]

    def target(self, leg: int, path, touchdown: float, stance: float, v_error) -> FootholdTarget:
        """Steps 1-2 for the swing landing at `touchdown` and followed by `stance` seconds of
        stance, on `path` (df_planner.body_reference.ReferencePath); v_error = measured minus
        commanded world velocity (vx, vy), and optionally measured minus reference lateral position
        (y): (ex, ey[, ey_position])."""
        ox, oy = self._offsets[leg]
        ex, ey = v_error[0], v_error[1]
        k = self.params.velocity_feedback_gain
        # lateral feedback: velocity (Raibert / capture point) and, with lateral_position_gain, the
        # body's lateral offset from its reference (on a beam: from the axis)
        lateral = k * ey + (self.params.lateral_position_gain * v_error[2] if len(v_error) > 2 else 0.0)
        half = 0.5 * stance
        x, y, yaw, vx, vy = path.sample_at(touchdown)
        c, s = math.cos(yaw), math.sin(yaw)
        # Hip at touchdown + v_ref T_stance / 2 + k (v - v_cmd) (+ k_y (y - y_ref)).
        ax = x + c * ox - s * oy + half * vx + k * ex
        ay = y + s * ox + c * oy + half * vy + lateral
        xm, ym, yawm, _, _ = path.sample_at(touchdown + half)
        c, s = math.cos(yawm), math.sin(yawm)
        centre = (xm + c * ox - s * oy, ym + s * ox + c * oy)
        beam_clipped = False
        if self.beams.beams:
            w, axis = self.beams.weight_at(ax, ym)
            if w > 0.0:
                y_beam = axis + self._side[leg] * self._beam_stance(ax, axis, abs(oy)) + lateral
                ay = w * y_beam + (1.0 - w) * ay
                beam = self.beams.beam_under(ax, ay)
                if beam is not None:
                    r, margin = self.params.foot_radius, self.params.beam_edge_margin
                    lo = beam.y_min + r + margin
                    hi = beam.y_max - r - margin
                    wanted = ay
                    ay = min(max(ay, lo), hi) if lo <= hi else beam.axis_y
                    beam_clipped = abs(ay - wanted) > CLIP_TOLERANCE
        return FootholdTarget((ax, ay), centre, beam_clipped)

    def _beam_stance(self, x: float, axis: float, nominal: float) -> float:
        p = self.params
        beam = self.beams.beam_under(x, axis)
        if beam is None:
            return p.stance_width_on_beam
        room = 0.5 * (beam.y_max - beam.y_min) - p.foot_radius - p.beam_edge_margin - p.beam_stance_margin
        return max(p.stance_width_on_beam, min(nominal, room))

    def place(self, target: FootholdTarget, prefer=None, liftoff=None) -> Foothold:
        """Steps 3-4. `prefer`: the previous plan's foothold for the same swing; `liftoff`: where
        the foot left (or will leave) the ground. Both (x, y, z) or None."""
        raster = self.raster
        reach, r = self.geometry.reach_radius, self.params.foot_radius
        px, py = target.aim
        cx, cy = target.reach_centre
        dx, dy = px - cx, py - cy
        n = math.hypot(dx, dy)
        if n > reach:
            px, py = cx + dx * reach / n, cy + dy * reach / n
        valid = True
        note = ""
        if raster.foothold_margin(px, py) < 0.0:
            pref = None if prefer is None else prefer[:2]
            q, found = raster.project((px, py), (cx, cy), reach, pref, self.params.continuity_weight)
            if found:
                px, py = float(q[0]), float(q[1])
            else:
                valid = False
                if prefer is not None and raster.foothold_margin(prefer[0], prefer[1]) >= 0.0:
                    px, py = prefer[0], prefer[1]
                    note = "no safe cell within reach: keeping the previous foothold"
                else:
                    q, found = raster.project((px, py), (px, py), 2.0 * reach)
                    if found:
                        px, py = float(q[0]), float(q[1])
                        note = "no safe cell within reach: nearest safe point beyond it"
                    elif liftoff is not None:
                        px, py = float(liftoff[0]), float(liftoff[1])
                        note = "no safe cell near: stepping back to the lift-off point"
                    else:
                        note = "no safe cell near"
        top = raster.surface_height_at(px, py)
        if top is None:
            top = float(liftoff[2]) - r if liftoff is not None else raster.terrain.floor_height
        ax, ay = target.aim
        clipped = target.beam_clipped or math.hypot(px - ax, py - ay) > CLIP_TOLERANCE
        return Foothold((px, py, top + r), valid, clipped, note)
