"""Episode rendering (GIF, MP4, PNG strips)."""
