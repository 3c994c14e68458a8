"""Sensor models: truth in, measurement out (truth is kept by the plant)."""
