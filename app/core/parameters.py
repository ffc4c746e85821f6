"""A scene's user-facing parameters: one table, the single source of ranges and checks.

Each entry names the parameter (label with symbol and word, thesis source, unit), says what
values it accepts, and reads and writes it on the headless task. The browser panel builds
its widgets from the table, `record --script` and the assessments set values through it, so
that what a user turns and what an experiment measures cannot drift apart. A refused value
raises ValueError naming the parameter, the value and what is allowed, and changes nothing.

A setter receives a value the entry has checked. Entries whose value lives in a task's
frozen parameters use `params_field`, which replaces one dotted field with
`dataclasses.replace` and hands the new parameters to the task's ``set_params``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from controllers.so3 import quaternion_matrix

Getter = Callable[[Any], Any]
Setter = Callable[[Any, Any], None]


def finite_vector(value: object, size: int, what: str) -> np.ndarray:
    """``value`` as a new float array of ``size`` finite numbers, or a ValueError naming
    ``what``. Always a copy: a gizmo's pose is viser's handle array, which viser later
    overwrites in place (a command built from a view would apply the later value)."""
    try:
        array = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{what} must be {size} numbers, got {value!r}") from None
    if array.shape != (size,):
        raise ValueError(f"{what} must be {size} numbers, got {array.size}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what} must be finite, got {array.tolist()}")
    return array


def finite_pose(position: object, wxyz: object, what: str) -> tuple[np.ndarray, np.ndarray]:
    """A gizmo's (position, rotation matrix) from its position and wxyz quaternion, checked:
    finite numbers and a non-zero quaternion (normalised here), or a ValueError."""
    p = finite_vector(position, 3, f"{what} position")
    q = finite_vector(wxyz, 4, f"{what} orientation")
    largest = float(np.max(np.abs(q)))
    if largest < 1e-9:
        raise ValueError(f"{what} orientation must be a non-zero quaternion")
    q = q / largest  # the norm of a huge quaternion would overflow
    return p, quaternion_matrix(q / np.linalg.norm(q))


@dataclasses.dataclass(frozen=True)
class Number:
    """A real parameter in [low, high] (a slider)."""

    key: str
    label: str
    source: str
    low: float
    high: float
    step: float
    get: Getter
    set: Setter
    enabled: Callable[[Any], bool] | None = None
    """When given and false, another setting decides this one (``decided_by``): the panel
    shows the value in force and disables the widget, and a value sent anyway is refused."""
    decided_by: str = ""
    """The key of the setting that decides this one while ``enabled`` is false."""

    def check(self, value: object) -> float:
        refusal = f"{self.label} must be a number in [{self.low:g}, {self.high:g}], got {value!r}"
        if isinstance(value, bool):
            raise ValueError(refusal)
        try:
            number = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError, OverflowError):
            raise ValueError(refusal) from None
        if not (math.isfinite(number) and self.low <= number <= self.high):
            raise ValueError(refusal)
        return number


@dataclasses.dataclass(frozen=True)
class Choice:
    """One of a fixed set of names (a dropdown)."""

    key: str
    label: str
    source: str
    options: tuple[str, ...]
    get: Getter
    set: Setter
    enabled: Callable[[Any], bool] | None = None
    decided_by: str = ""

    def check(self, value: object) -> str:
        if not isinstance(value, str) or value not in self.options:
            raise ValueError(f"{self.label} must be one of {list(self.options)}, got {value!r}")
        return value


@dataclasses.dataclass(frozen=True)
class Flag:
    """On or off (a checkbox)."""

    key: str
    label: str
    source: str
    get: Getter
    set: Setter
    enabled: Callable[[Any], bool] | None = None
    decided_by: str = ""

    def check(self, value: object) -> bool:
        if not isinstance(value, bool | np.bool_):
            raise ValueError(f"{self.label} must be true or false, got {value!r}")
        return bool(value)


Parameter = Number | Choice | Flag


@dataclasses.dataclass(frozen=True)
class Action:
    """A button: calls the task's script action ``action`` with no arguments."""

    label: str
    action: str

    def __post_init__(self) -> None:
        if not self.action:
            raise ValueError(f"button {self.label!r} needs an action name")

    def __call__(self, task: Any) -> None:
        task.script_actions()[self.action]()


class ParameterTable:
    """A scene's parameters by key, and its buttons."""

    def __init__(self, parameters: Sequence[Parameter], actions: Sequence[Action] = ()) -> None:
        keys = [p.key for p in parameters]
        if len(set(keys)) != len(keys):
            raise ValueError(f"parameter keys must be unique: {keys}")
        self.parameters: dict[str, Parameter] = {p.key: p for p in parameters}
        for p in parameters:
            if (p.enabled is None) != (p.decided_by == "") or (
                p.decided_by and p.decided_by not in self.parameters
            ):
                raise ValueError(
                    f"{p.key}: a setting another decides needs `enabled` and `decided_by` "
                    f"(a key of this table), got decided_by={p.decided_by!r}"
                )
        self.actions = tuple(actions)

    def __iter__(self):
        return iter(self.parameters.values())

    def __len__(self) -> int:
        return len(self.parameters)

    def entry(self, key: str) -> Parameter:
        try:
            return self.parameters[key]
        except (KeyError, TypeError):  # TypeError: an unhashable name
            raise ValueError(
                f"unknown parameter {key!r}; this scene has {sorted(self.parameters)}"
            ) from None

    def check(self, key: str, value: object) -> Any:
        """The checked value of parameter ``key`` (ValueError if unknown or refused)."""
        return self.entry(key).check(value)

    def decided(self, task: Any, key: str) -> str | None:
        """Why parameter ``key`` cannot be changed now, naming the setting that decides it
        by its label ("decided by τ allocation = auto"), or None when it can."""
        entry = self.entry(key)
        if entry.enabled is None or entry.enabled(task):
            return None
        decider = self.parameters[entry.decided_by]
        return f"decided by {decider.label} = {shown_value(decider.get(task))}"

    def set(self, task: Any, key: str, value: object) -> None:
        """Check and apply one value to ``task`` (on the thread that owns the task)."""
        entry = self.entry(key)
        checked = entry.check(value)
        reason = self.decided(task, key)
        if reason is not None:
            raise ValueError(f"{entry.label} is {reason}: your value {value!r} is not used")
        entry.set(task, checked)

    def values(self, task: Any) -> dict[str, Any]:
        return {p.key: p.get(task) for p in self}


def shown_value(value: object) -> str:
    """A parameter's value as the panel shows it: on / off, a number in short form."""
    if isinstance(value, bool | np.bool_):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _replace_path(params: Any, path: Sequence[str], value: Any) -> Any:
    if len(path) == 1:
        return dataclasses.replace(params, **{path[0]: value})
    inner = getattr(params, path[0])
    return dataclasses.replace(params, **{path[0]: _replace_path(inner, path[1:], value)})


def params_field(path: str) -> tuple[Getter, Setter]:
    """Getter and setter of the dotted field ``path`` of ``task.params`` (a frozen
    dataclass), written back through ``task.set_params`` (which may validate further)."""
    names = path.split(".")

    def get(task: Any) -> Any:
        value = task.params
        for name in names:
            value = getattr(value, name)
        return value

    def set_(task: Any, value: Any) -> None:
        task.set_params(_replace_path(task.params, names, value))

    return get, set_
