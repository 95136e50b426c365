"""The application layer: one module per ``heightnav`` sub-command, each with
``add_parser(sub)`` (its flags) and ``run(args) -> exit code``; :mod:`heightnav.cli`
builds the parser from them and handles errors.
"""

COMMANDS = ("demo", "render", "view", "train", "eval", "report", "export", "ros", "plot_curve",
            "bench", "sweep", "models", "scenarios", "calibrate")
"""The modules, in the order ``heightnav --help`` lists their commands."""
