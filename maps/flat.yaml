# Flat ground; format in docs/maps.md.
format: df_map/1
name: flat
floor: {height: 0.0, walkable: true}
surfaces: []
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 1.0}
