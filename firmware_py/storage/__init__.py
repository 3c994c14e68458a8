"""Emulated EEPROM image, parameters, gain table and mission store."""
