"""MJCF models bundled with gearmj (installed as the package ``gearmj._mjcf``)."""
