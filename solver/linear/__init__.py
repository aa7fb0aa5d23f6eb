"""Linear analyses: complex modes, MAC tracking, Campbell, harmonic responses."""
