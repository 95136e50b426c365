"""Recorded pedestrian crowds: the shipped ETH/UCY scenes and a loader for the common
``frame ped_id x y`` text format, with each file's time base explicit.

    from heightnav.crowds import load_scene, load_recording
    eth = load_scene("eth")                      # shipped (data/scenes.yaml)
    mine = load_recording("site.txt", fps=25.0)  # a recording of your own
    tracks = eth.resample(0.25)                  # positions every 0.25 s, per person
"""

from .io import CrowdError, Recording, Track, load_recording, load_scene, shipped_scenes

__all__ = ["CrowdError", "Recording", "Track", "load_recording", "load_scene",
           "shipped_scenes"]
