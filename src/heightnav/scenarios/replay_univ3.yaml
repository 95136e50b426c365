# Recorded people for TRAINING (issue 18): the ETH/UCY 'univ3' recording (UCY students03)
# replayed at its real speed in a virtual 12 m arena around its middle, set up as
# replay_univ. No table of heightnav tests on it: the robust HEIGHT trains on it and is
# tested on the other recordings (replay_eth, _hotel, _univ, _zara1, _zara2). It is the
# same campus square as 'univ' (students01), filmed at another time with other people.
# Nobody in it reacts to the robot; start and goal 5-6 m apart across the main flow.
name: replay_univ3
humans:
  count_min: 0
  count_max: 0
  static_min: 0
  static_max: 0
  replay: {scenes: [univ3], robot_path: across}
obstacles: {count_min: 0, count_max: 0}
