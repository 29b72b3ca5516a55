"""Simulated muscle weakness: scale the active force of the MyoHand's muscles.

MyoSuite's sarcopenia (``envs/myo/base_v0.py``) multiplies every muscle's maximum active force
(``gainprm[2]``) by 0.5 and leaves the passive force (the force–length ``biasprm`` curve) unchanged; so
do these profiles. A profile may weaken muscle groups or single muscles by their own factor.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from collections.abc import Mapping

import mujoco
import numpy as np

from exoglove.errors import UserError

#: The MyoHand's 39 muscles by function.
MUSCLE_GROUPS: dict[str, tuple[str, ...]] = {
    "wrist": ("ECRL", "ECRB", "ECU", "FCR", "FCU", "PL", "PT", "PQ"),
    "finger_flexors": ("FDS2", "FDS3", "FDS4", "FDS5", "FDP2", "FDP3", "FDP4", "FDP5"),
    "finger_extensors": ("EDC2", "EDC3", "EDC4", "EDC5", "EDM", "EIP"),
    "thumb": ("EPL", "EPB", "FPL", "APL", "OP"),
    "intrinsics": tuple(f"{m}{f}" for f in (2, 3, 4, 5) for m in ("RI", "LU_RB", "UI_UB")),
}
MUSCLES = tuple(m for group in MUSCLE_GROUPS.values() for m in group)
#: MyoSuite's factor for the active muscle force under sarcopenia.
SARCOPENIA_FACTOR = 0.5


class ImpairmentError(UserError):
    """An impairment profile that names an unknown muscle or group or a factor outside [0, 1]."""


@dataclasses.dataclass(frozen=True)
class Impairment:
    """Factors on the maximum active force: ``everything`` for all muscles, then per group, then per
    muscle (the most specific wins).

    Attributes:
        name: Label in reports, e.g. ``sarcopenia``.
        everything: Factor for every muscle.
        groups: (group, factor) pairs; groups are the keys of :data:`MUSCLE_GROUPS`.
        muscles: (muscle, factor) pairs; muscles are the MyoHand's actuator names.
    """

    name: str = "healthy"
    everything: float = 1.0
    groups: tuple[tuple[str, float], ...] = ()
    muscles: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        _check_factor("everything", self.everything)
        for group, factor in self.groups:
            if group not in MUSCLE_GROUPS:
                raise ImpairmentError(f"unknown muscle group {group!r}; valid groups are: {', '.join(MUSCLE_GROUPS)}")
            _check_factor(f"groups.{group}", factor)
        for muscle, factor in self.muscles:
            if muscle not in MUSCLES:
                raise ImpairmentError(f"unknown muscle {muscle!r}; valid muscles are: {', '.join(MUSCLES)}")
            _check_factor(f"muscles.{muscle}", factor)

    def factors(self) -> dict[str, float]:
        """The factor of each of the 39 muscles."""
        factors = dict.fromkeys(MUSCLES, self.everything)
        for group, factor in self.groups:
            factors.update(dict.fromkeys(MUSCLE_GROUPS[group], factor))
        factors.update(dict(self.muscles))
        return factors

    @classmethod
    def from_mapping(cls, values: Mapping) -> Impairment:
        """From a config mapping: ``{"name", "everything", "groups": {..}, "muscles": {..}}``."""
        unknown = set(values) - {"name", "everything", "groups", "muscles"}
        if unknown:
            raise ImpairmentError(f"unknown impairment fields {sorted(unknown)}; valid: name, everything, groups, muscles")
        return cls(name=str(values.get("name", "custom")), everything=float(values.get("everything", 1.0)),
                   groups=tuple((k, float(v)) for k, v in dict(values.get("groups", {})).items()),
                   muscles=tuple((k, float(v)) for k, v in dict(values.get("muscles", {})).items()))


def _check_factor(field: str, factor: float) -> None:
    if not 0.0 <= factor <= 1.0:
        raise ImpairmentError(f"impairment factor {field} = {factor} is outside [0, 1]")


HEALTHY = Impairment()
SARCOPENIA = Impairment(name="sarcopenia", everything=SARCOPENIA_FACTOR)
PROFILES = {"healthy": HEALTHY, "sarcopenia": SARCOPENIA}


def profile(name: str) -> Impairment:
    """A named impairment profile."""
    if name not in PROFILES:
        raise ImpairmentError(f"unknown impairment {name!r}; valid impairments are: {', '.join(PROFILES)}")
    return PROFILES[name]


def load_impairment(name_or_file: str) -> Impairment:
    """A named profile (:data:`PROFILES`) or a YAML/JSON file with name, everything, groups, muscles:
    what every command and config that takes an impairment accepts."""
    if name_or_file in PROFILES:
        return profile(name_or_file)
    path = Path(name_or_file)
    if not path.is_file():
        raise ImpairmentError(f"unknown impairment {name_or_file!r}; valid impairments are: {', '.join(PROFILES)} "
                              "or a YAML file with name, everything, groups, muscles")
    from exoglove.files import read_yaml

    values = read_yaml(path)
    if not isinstance(values, dict):
        raise ImpairmentError(f"{path}: an impairment file holds a mapping (name, everything, groups, muscles)")
    try:
        return Impairment.from_mapping(values)
    except ImpairmentError as error:
        raise ImpairmentError(f"{path}: {error}") from None


def muscle_factors(model: mujoco.MjModel, impairment: Impairment | None) -> np.ndarray:
    """The impairment's factor of each of ``model``'s muscles, in actuator order (ones for ``None``)."""
    muscles = np.flatnonzero(model.actuator_dyntype == mujoco.mjtDyn.mjDYN_MUSCLE)
    if impairment is None:
        return np.ones(len(muscles))
    factors = impairment.factors()
    return np.array([factors[model.actuator(i).name] for i in muscles])


def apply_impairment(spec: mujoco.MjSpec, impairment: Impairment) -> None:
    """Scale each muscle's maximum active force (``gainprm[2]``) in ``spec``; passive force unchanged."""
    for muscle, factor in impairment.factors().items():
        actuator = spec.actuator(muscle)
        gain = list(actuator.gainprm)
        gain[2] *= factor
        actuator.gainprm = gain
