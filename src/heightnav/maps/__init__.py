"""Maps shipped with heightnav (map_server YAML + PGM); ``dev/draw_maps.py`` in the
repository draws them."""
