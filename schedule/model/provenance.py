"""How a schedule was made: the chain of planning steps, each with its parameters.

A schedule of the time-domain NLP, for example, comes from a searched route,
refined by the path-rate NLP at two chart offsets, then by the time-domain NLP::

    search (route 1-2) > path-rate NLP (chart_offset 0.002) > path-rate NLP (chart_offset 0.001)
    > time-domain NLP (chart_offset 0.00025)

Its :attr:`Provenance.method` is the last step's method, ``"time-domain NLP"``;
its :attr:`Provenance.label`, the line above, names it uniquely among a
solve's candidates (the keys of ``summary.json``'s ``candidates`` and
``rejected``). A baseline is one step whose method is the baseline's name,
so its label is that name (``"min_delay_robot1_first"``).
"""

from __future__ import annotations

from dataclasses import dataclass

#: A step's parameter value: a number (a chart offset, a blend share) or a word (a route's label).
Parameter = float | str


@dataclass(frozen=True)
class Step:
    """One planning step.

    Parameters
    ----------
    method : str
        What the step does: a baseline's name, ``"search"``, ``"path-rate NLP"``,
        ``"time-domain NLP"``, ``"handshake plan"`` or ``"jerk-limited"``.
    parameters : tuple of (str, float or str)
        Its parameters in order, for example ``(("chart_offset", 0.001),)``
        (chart offsets in units of s).
    """

    method: str
    parameters: tuple[tuple[str, Parameter], ...] = ()

    @property
    def label(self) -> str:
        """``method (name value, ...)``, or the method alone without parameters."""
        if not self.parameters:
            return self.method
        return f"{self.method} ({', '.join(f'{name} {_shown(value)}' for name, value in self.parameters)})"

    def as_dict(self) -> dict[str, Parameter]:
        """``{"step": method, name: value, ...}``: one entry of ``summary.json``'s ``provenance``."""
        return {"step": self.method, **dict(self.parameters)}


@dataclass(frozen=True)
class Provenance:
    """The steps that made a schedule, first to last.

    Parameters
    ----------
    steps : tuple of Step
        At least one.
    """

    steps: tuple[Step, ...]

    @classmethod
    def start(cls, method: str, **parameters: Parameter) -> Provenance:
        """A schedule made in one step."""
        return cls((Step(method, tuple(parameters.items())),))

    def then(self, method: str, **parameters: Parameter) -> Provenance:
        """This schedule refined by one more step."""
        return Provenance((*self.steps, Step(method, tuple(parameters.items()))))

    def refined(self, **parameters: Parameter) -> Provenance:
        """The same steps, the last with more parameters (a blend of its result with a bolder one)."""
        *before, last = self.steps
        return Provenance((*before, Step(last.method, (*last.parameters, *parameters.items()))))

    @property
    def method(self) -> str:
        """The last step's method: the short name of how the schedule was made."""
        return self.steps[-1].method

    @property
    def label(self) -> str:
        """Every step's label joined by ``" > "``: unique among a solve's candidates."""
        return " > ".join(step.label for step in self.steps)

    def as_list(self) -> list[dict[str, Parameter]]:
        """``summary.json``'s ``provenance``: one object per step, first to last."""
        return [step.as_dict() for step in self.steps]


def _shown(value: Parameter) -> str:
    """A parameter as the label shows it (numbers in their shortest form)."""
    return f"{value:g}" if isinstance(value, float) else str(value)
