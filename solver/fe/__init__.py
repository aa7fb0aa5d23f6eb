"""Rotor finite elements: beam elements, disks, bearings, assembly, statics."""
