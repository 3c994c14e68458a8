"""MAVLink services on the GCS links, split like PX4's mavlink module: services.py composes
router, commands, streams/, parameters, missions, probes and ftp; views.py types what they read."""
