"""One outcome type for every solver result (thrust, coupled, modal, transient, harmonic balance).

Each result object carries an :class:`Outcome`: a :class:`Status`, a human-readable
message and work counters (Reynolds solves, Newton iterations, force evaluations, …), in
the manner of scipy's ``OptimizeResult`` (``status``, ``message``, ``nfev``) and diffrax's
``RESULTS``. The status values are the strings written to JSON and shown in tables.

Vocabulary:

- ``ok``: the computation succeeded.
- ``outside_domain``: the state is outside the model's domain (a surrogate's training
  domain, the bearing's barrel, the collar plane reaching a pad's pivot line).
- ``film_failure``: a film is at or below the failure threshold (SPEC §3: FAILED).
- ``not_converged``: an iteration did not converge (pad tilt, cavitation set, Newton).
- ``no_root``: a sought equilibrium does not exist in the admissible range.
- ``interrupted``: stopped by the user (Ctrl-C, Cancel); what was computed is kept.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from types import MappingProxyType


class Status(StrEnum):
    """Outcome of a computation; the value is the JSON/table word."""

    OK = "ok"
    OUTSIDE_DOMAIN = "outside_domain"
    FILM_FAILURE = "film_failure"
    NOT_CONVERGED = "not_converged"
    NO_ROOT = "no_root"
    INTERRUPTED = "interrupted"

    @property
    def failed(self) -> bool:
        return self is not Status.OK


@dataclass(frozen=True)
class Outcome:
    """Status, message and work counters of one computation (counters are read-only)."""

    status: Status = Status.OK
    message: str = ""
    counters: Mapping[str, int | float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status(self.status))
        object.__setattr__(self, "counters", MappingProxyType(dict(self.counters)))

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def failed(self) -> bool:
        return self.status is not Status.OK

    def as_dict(self) -> dict:
        """JSON record: ``{"status", "message", "counters"}``."""
        return {
            "status": str(self.status),
            "message": self.message,
            "counters": dict(self.counters),
        }


class SolverError(RuntimeError):
    """A computation that cannot return a physical result; carries its :class:`Outcome`.

    The CLI turns it into a one-line error (exit status 2)."""

    def __init__(self, outcome: Outcome | str, status: Status = Status.NOT_CONVERGED):
        if isinstance(outcome, str):
            outcome = Outcome(status, outcome)
        super().__init__(outcome.message)
        self.outcome = outcome

    @property
    def status(self) -> Status:
        return self.outcome.status
