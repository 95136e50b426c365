"""Maps shipped with heightnav (map_server YAML + PGM); ``draw_maps`` regenerates them."""
