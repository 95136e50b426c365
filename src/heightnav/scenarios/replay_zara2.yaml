# Recorded people (issue 18): the ETH/UCY 'zara2' recording replayed at its real speed in a
# virtual 12 m arena around its middle (heightnav.crowds; data/README.md for the source
# and terms). Nobody in it reacts to the robot. The robot (TurtleBot 2, as in 'train')
# crosses the main walking direction, start and goal 5-6 m apart; no obstacles.
name: replay_zara2
humans:
  count_min: 0
  count_max: 0
  static_min: 0
  static_max: 0
  replay: {scenes: [zara2], robot_path: across}
obstacles: {count_min: 0, count_max: 0}
