"""The viser browser explorer: a thin layer that reads solver results and draws them.

``compute`` (the one adapter onto the solver), ``jobs`` (cache of operating points, worker
queues, background sweeps), ``session`` (one browser tab's state), ``scene`` (a tab's 3D
nodes), ``panels`` (a tab's GUI and texts), ``motion`` (mode shapes at physical
amplitudes), ``geometry`` (scene meshes from the model file, pure numpy/trimesh),
``plots`` (matplotlib figures), ``export`` (JSON/CSV/PNG, downloads), ``animation`` (the
frame clock), ``app`` (composes them). Launch with ``ssv explore`` or ``python -m explorer``.
"""
