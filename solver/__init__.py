"""Numerical engine: rotor finite elements, thrust bearing, linear and nonlinear analyses.

Importing :mod:`solver` has no side effects on the host process: BLAS thread pools are
left alone. Kernels made of many small dense and banded factorizations pin OpenBLAS to one
thread for the duration of their call only (:mod:`solver._blas`, SPEC §3).
"""
