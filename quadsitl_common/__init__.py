"""Facts shared by all three processes: MAVLink-over-UDP framing and the flat-earth projection.

Kept apart so that the firmware never imports the plant (a real board has no
plant) and neither has its own copy of these.
"""
