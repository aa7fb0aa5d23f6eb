"""The viser browser explorer: a thin layer that reads solver results and draws them.

``geometry`` (scene meshes from the model file, pure numpy/trimesh), ``compute`` (the one
adapter onto the solver), ``plots`` (matplotlib figures), ``export`` (JSON/CSV), ``app``
(the viser app). Launch with ``ssv explore`` or ``python -m explorer``.
"""
