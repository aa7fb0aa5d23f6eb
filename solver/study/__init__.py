"""Parameter studies of the nonlinear time integration (issue 11, item 9; docs/studies.md).

A study file (TOML) lists or grids ``ssv simulate`` cases; :func:`run_study` runs them on
the parallel runner (:mod:`solver.doe.runner`: a local Dask cluster by default, an existing
one by address, resumable), one ``ssv-time-history`` record per case; :func:`summary_dict`
labels the spectral peaks of the chosen channels and tabulates their amplitudes against the
swept parameters.

- :func:`read_study` -> :class:`Study` (:class:`Case`, :class:`Analysis`), errors
  :class:`StudyError` naming file, case and field (:mod:`.spec`)
- :func:`run_case` (the runner's function; a case's arguments of
  :func:`solver.transient.simulate` from :func:`solver.cli.simulate.simulate_arguments`),
  :func:`run_study` -> :class:`StudyRun` (:mod:`.run`)
- :func:`summary_dict`, :func:`write_summary`, :func:`summary_table` (:mod:`.summary`)
"""

from solver.study.run import StudyRun, run_case, run_study
from solver.study.spec import Analysis, Case, Study, StudyError, read_study
from solver.study.summary import summary_dict, summary_table, write_summary

__all__ = [
    "Analysis",
    "Case",
    "Study",
    "StudyError",
    "StudyRun",
    "read_study",
    "run_case",
    "run_study",
    "summary_dict",
    "summary_table",
    "write_summary",
]
