# Training distribution of Table II: 5-9 dynamic humans plus 0-2 static ones, 8-12
# obstacles, TurtleBot 2 wheels. Every field not set here keeps its default
# (heightnav.config: the world of the authors' simulator; docs/fidelity.md).
name: train
humans: {count_min: 5, count_max: 9, static_min: 0, static_max: 2}
obstacles: {count_min: 8, count_max: 12}
