"""Gravity, atmosphere, wind and ground."""
