"""Numbers only: profile types, mechanics, trajectories, control, statistics.

No files, no printing."""
