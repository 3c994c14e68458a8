"""Gain design from seed 001 (Velosa 2011, ch. IV and VI), pure maths: no I/O, no HAL.

Used by the firmware at boot (the default table of a wiped EEPROM) and by the ground
tool ``quadsitl gains``.
"""
