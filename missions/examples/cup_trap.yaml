# The start is inside a cup-shaped no-fly zone whose opening faces away from the goal: the only way
# out is backwards (west), then round the cup to the goal in the east. Metres east/north of home.
name: cup_trap
vehicle_type: copter
margin_m: 5
cruise_altitude_m: 25
home: [47.397742, 8.545594, 488.0]
start_m: [0, 0]
goal_m: [400, 0]
fence:
  inclusion:
    - polygon_m: [[-300, -300], [600, -300], [600, 300], [-300, 300]]
  exclusion:
    # a U open to the west: outer walls at x = -60..80, y = -80..80; cavity x < 50, |y| < 50
    - polygon_m: [[-60, -80], [80, -80], [80, 80], [-60, 80], [-60, 50], [50, 50], [50, -50], [-60, -50]]
