"""Camera source plugins for a rig (``app.rig``): each one file here and one line in ``registry.SOURCES``."""
