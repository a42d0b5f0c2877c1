"""The diagnoser's class set, declared once: which rotors are classes, how a scenario's health
string maps to a class, and the names derived from a class (probability columns, plot labels).

Why one module: the class set {healthy, rotor 1, rotor 2, rotor 6} of the paper (Dutta et al.
§III: rotors 1, 2 and 6 stand for the three distinct boom positions relative to the flight
direction, by the hexacopter's left-right symmetry) used to be a literal in five modules and the
``"rotor<k>"`` health string was parsed in four; a 7-class problem (every rotor a class) or
another vehicle touched all of them.

Public API::

    ClassSet(rotors)                 frozen; .classes = (0, *rotors), .names, .prob_columns,
                                     .index(label), .rotors
    PAPER = ClassSet((1, 2, 6))      the paper's set (the default)
    every_rotor(n_rotors=6)          healthy + rotors 1..n
    from_config(cfg)                 healthy + ``model.regression.rotors`` (the one config key that
                                     already lists the fault classes: each class needs its
                                     quantifier); ``model.classes = paper | every_rotor`` wins
                                     where the schema carries it
    parse_health(health, rotor=None, where='') -> int
                                     0 for 'healthy'/'gust', k for 'rotor<k>' (``rotor``, when
                                     given and non-zero, must agree); ValueError naming the value
    health_string(label) -> str      'healthy' or 'rotor<k>'
    prob_column(label) -> str        'p_healthy' or 'p_rotor<k>'
    class_name(label) -> str         'healthy' or 'rotor k' (plots, tables)
    plot_style(label) -> (marker, colour)
                                     the paper's markers for healthy and rotors 1, 2, 6 (§IV.A),
                                     a square in a cycled colour for any other rotor
    prob_column_class(column) -> int | None
                                     the class of a 'p_<health>' decision column (None otherwise)

Label 0 is healthy; label k > 0 is "rotor k degraded". A gust record is healthy: the gust is a
disturbance, not a fault class (mission.md §3).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

HEALTHY = 0
HEALTHY_KINDS = ("healthy", "gust")
_ROTOR_RE = re.compile(r"rotor([1-9][0-9]*)")
NAMED_SETS = ("paper", "every_rotor")


def health_string(label: int) -> str:
    """'healthy' for 0, 'rotor<k>' for a fault class k."""
    k = int(label)
    if k < 0:
        raise ValueError(f"label = {k} is not a class (0 healthy or a rotor number >= 1)")
    return "healthy" if k == HEALTHY else f"rotor{k}"


def prob_column(label: int) -> str:
    """Name of the probability column of a class in the monitor decisions."""
    return "p_" + health_string(label)


# paper §IV.A: + green healthy, * / o / x for rotor 1 / 2 / 6
PAPER_PLOT_STYLE = {0: ("+", "tab:green"), 1: ("*", "tab:red"), 2: ("o", "tab:blue"),
                    6: ("x", "darkviolet")}


def plot_style(label: int) -> tuple[str, str]:
    """(matplotlib marker, colour) of a class in every plot (report and monitor alike)."""
    k = int(label)
    return PAPER_PLOT_STYLE.get(k, ("s", f"C{k % 10}"))


def prob_column_class(column: str) -> int | None:
    """The class whose probability a decision column holds ('p_rotor3' -> 3, 'p_healthy' -> 0),
    None for any other column."""
    if not column.startswith("p_"):
        return None
    try:
        return parse_health(column[2:])
    except ValueError:
        return None


def class_name(label: int) -> str:
    """Human name of a class: 'healthy' or 'rotor k'."""
    k = int(label)
    return "healthy" if k == HEALTHY else f"rotor {k}"


def parse_health(health: Any, rotor: Any = None, where: str = "") -> int:
    """The class of a scenario's health string: 0 for healthy/gust, k for 'rotor<k>'.

    ``rotor`` (the metadata's rotor field), when present and non-zero, is the faulty rotor and
    must agree with the string. ``where`` prefixes the error (e.g. "scenario 'x'").
    """
    h = str(health if health is not None else "")
    pre = f"{where}: " if where else ""
    if h in HEALTHY_KINDS:
        return HEALTHY
    m = _ROTOR_RE.fullmatch(h)
    if m is None:
        raise ValueError(f"{pre}health = {h!r} is not one of healthy|gust|rotor<k> (k >= 1)")
    k = int(m.group(1))
    if not _missing(rotor):
        try:
            r = int(rotor)
        except (TypeError, ValueError):
            raise ValueError(f"{pre}rotor = {rotor!r} is not a rotor number") from None
        if r != 0 and r != k:
            raise ValueError(f"{pre}rotor = {r} disagrees with health = {h!r}")
    return k


def _missing(v: Any) -> bool:
    """None, '', 0, NaN or pandas NA: the metadata carries no rotor."""
    return v is None or str(v) in ("", "0", "<NA>", "nan", "None")


@dataclass(frozen=True)
class ClassSet:
    """Healthy plus the fault classes ``rotors`` (sorted, distinct, >= 1)."""

    rotors: tuple[int, ...]

    def __post_init__(self) -> None:
        r = tuple(int(k) for k in self.rotors)
        if not r or any(k < 1 for k in r) or len(set(r)) != len(r) or list(r) != sorted(r):
            raise ValueError(f"class set: rotors = {list(r)} must be distinct rotor numbers >= 1 "
                             "in increasing order")
        object.__setattr__(self, "rotors", r)

    @property
    def classes(self) -> tuple[int, ...]:
        return (HEALTHY, *self.rotors)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(class_name(k) for k in self.classes)

    @property
    def prob_columns(self) -> tuple[str, ...]:
        return tuple(prob_column(k) for k in self.classes)

    def __len__(self) -> int:
        return len(self.classes)

    def __iter__(self):  # noqa: ANN204 - iterate the class labels
        return iter(self.classes)

    def index(self, label: int) -> int:
        """Position of a class label in ``classes``; ValueError naming the allowed labels."""
        try:
            return self.classes.index(int(label))
        except ValueError:
            raise ValueError(f"label = {label!r} is not among the classes "
                             f"{list(self.classes)}") from None

    def check_labels(self, labels: Iterable[Any], what: str = "labels") -> None:
        bad = sorted(set(int(v) for v in labels) - set(self.classes))
        if bad:
            raise ValueError(f"{what} {bad} are not among {list(self.classes)}")


PAPER = ClassSet((1, 2, 6))


def every_rotor(n_rotors: int = 6) -> ClassSet:
    """Healthy plus every rotor 1..n as its own class."""
    return ClassSet(tuple(range(1, int(n_rotors) + 1)))


def named(name: str, n_rotors: int = 6) -> ClassSet:
    """The class set called ``name`` (paper | every_rotor)."""
    if name == "paper":
        return PAPER
    if name == "every_rotor":
        return every_rotor(n_rotors)
    raise ValueError(f"model.classes = {name!r} is not one of {'|'.join(NAMED_SETS)}")


def _get(node: Any, key: str, default: Any = None) -> Any:
    if node is None:
        return default
    if isinstance(node, Mapping):
        return node.get(key, default)
    try:
        return node.get(key, default)  # DictConfig
    except AttributeError:
        return getattr(node, key, default)


def from_config(cfg: Any) -> ClassSet:
    """The class set of a composed configuration (module docstring)."""
    model = _get(cfg, "model")
    name = _get(model, "classes")
    if name is not None:
        return named(str(name))
    rotors: Sequence[int] | None = _get(_get(model, "regression"), "rotors")
    return PAPER if rotors is None else ClassSet(tuple(sorted(int(k) for k in rotors)))


def from_labels(classes: Sequence[int]) -> ClassSet:
    """The class set whose ``classes`` are ``classes`` (0 first)."""
    c = tuple(int(k) for k in classes)
    if not c or c[0] != HEALTHY:
        raise ValueError(f"classes = {list(c)} must start with 0 (healthy)")
    return ClassSet(c[1:])
