"""The pages' assets (scripts, styles, templates), read by :mod:`parkplan.viz.pages`."""
