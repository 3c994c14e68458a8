"""Gain design from seed 001 (Velosa 2011, ch. IV and VI), and seed 000's root-locus
compensators (Cardoso 2020, sec. 5.1, ``seed000``), pure maths: no I/O, no HAL.

Used by the firmware at boot (the default table of a wiped EEPROM) and by the ground
tool ``quadsitl gains``.
"""
