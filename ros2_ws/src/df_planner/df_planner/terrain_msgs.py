"""Messages the planner node needs that df_common.msg_conversions does not hold: the terrain it
plans on (std_msgs/String with the map YAML, nav_msgs/OccupancyGrid of foot traversability) and
the commanded twist. Imports ROS message packages; the core never imports this module."""

from geometry_msgs.msg import Twist
from nav_msgs.msg import OccupancyGrid
from std_msgs.msg import String

from df_planner.terrain_raster import TerrainRaster

TRAVERSABLE, NOT_TRAVERSABLE = 0, 100


def map_text_msg(text: str) -> String:
    return String(data=text)


def occupancy_grid_msg(raster: TerrainRaster, stamp, frame_id: str = "odom") -> OccupancyGrid:
    """Cell (row iy, column ix) at origin + ((ix, iy) + 0.5) * resolution: 0 where the whole foot
    fits on the surface, 100 where it does not. The grid's origin z is the floor height."""
    msg = OccupancyGrid()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.info.map_load_time = stamp
    msg.info.resolution = float(raster.resolution)
    msg.info.height, msg.info.width = (int(n) for n in raster.shape)
    msg.info.origin.position.x = float(raster.origin[0])
    msg.info.origin.position.y = float(raster.origin[1])
    msg.info.origin.position.z = float(raster.terrain.floor_height)
    msg.info.origin.orientation.w = 1.0
    msg.data = raster.occupancy_data()
    return msg


def twist_from_msg(msg: Twist):
    """(vx, vy, wz) of a geometry_msgs/Twist (base frame); entries as sent (NaN included: the
    planner's validate_twist refuses them)."""
    return (float(msg.linear.x), float(msg.linear.y), float(msg.angular.z))

