"""Telemetry streams, one function per message (PX4's mavlink/streams/, one class each there):
status.py (identity and health), state.py (attitude, position, targets, truth), home.py
(HOME_POSITION and its re-broadcast); rates.py is the table of rates; service.py sends each
stream when it is due and answers the message-interval commands."""
