# The scenario `companion demo` flies: a copter at PX4 SITL's default home plans around no-fly zones
# inside a concave (L-shaped) inclusion fence. The straight line from home to the goal crosses the
# long wall and a circle, so the planner has to go round. Positions are metres east/north of home
# (the *_m forms of the schema; see "File formats" in the README).
name: demo
vehicle_type: copter
margin_m: 5
cruise_altitude_m: 30
home: [47.397742, 8.545594, 488.0]     # latitude, longitude, altitude AMSL
goal_m: [700, 150]
fence:
  inclusion:
    - polygon_m: [[-200, -250], [800, -250], [800, 300], [500, 300], [500, 600], [-200, 600]]
  exclusion:
    - polygon_m: [[200, -120], [260, -120], [260, 260], [200, 260]]             # the long wall
    - polygon_m: [[380, -220], [470, -60], [340, -40]]                          # a triangle south of the line
    - polygon_m: [[360, 150], [440, 140], [470, 210], [420, 260], [350, 230]]  # a pentagon north of it
    - polygon_m: [[40, 420], [160, 420], [160, 470], [90, 440], [40, 470]]      # a notched block up north
    - circle: {center_m: [550, 60], radius_m: 45}
    - circle: {center_m: [100, 330], radius_m: 40}
    - circle: {center_m: [620, 240], radius_m: 30}
  return_point_m: [-20, -20]
