"""Registry of study kinds: ``KINDS[name]`` → a :class:`StudyKind` (its sections and ``run``).

A new kind is a module in this package that defines a :class:`StudyKind` subclass and is
added to :data:`KINDS` below (``register_kind`` does it for code outside the package).
"""

from aerostab.study.kinds.alpha_max_cdf import AlphaMaxCdfKind
from aerostab.study.kinds.base import KindOutputs, RunContext, StudyKind
from aerostab.study.kinds.bdot import BdotKind
from aerostab.study.kinds.bdot_synthesis import BdotSynthesisKind
from aerostab.study.kinds.critical_rates import CriticalRatesKind
from aerostab.study.kinds.design_bound import DesignBoundKind
from aerostab.study.kinds.design_optimisation import DesignOptimisationKind
from aerostab.study.kinds.hysteresis import HysteresisKind
from aerostab.study.kinds.magnetometer_coupling import MagnetometerCouplingKind
from aerostab.study.kinds.moment_characteristic import MomentCharacteristicKind
from aerostab.study.kinds.orbit_decay import OrbitDecayKind
from aerostab.study.kinds.resonance import ResonanceKind
from aerostab.study.kinds.resonance_map import ResonanceMapKind
from aerostab.study.kinds.torque_ratio import TorqueRatioKind
from aerostab.study.kinds.trajectory import TrajectoryKind

#: kind name → kind object, in the order ``aerostab list`` shows them.
KINDS: dict[str, StudyKind] = {}


def register_kind(kind: StudyKind) -> StudyKind:
    """Add a kind to :data:`KINDS` (an existing name is an error)."""
    if not kind.name or kind.name in KINDS:
        raise ValueError(f"study kind name {kind.name!r} is empty or already registered")
    KINDS[kind.name] = kind
    return kind


register_kind(TrajectoryKind())
register_kind(AlphaMaxCdfKind())
register_kind(MomentCharacteristicKind())
register_kind(TorqueRatioKind())
register_kind(DesignBoundKind())
register_kind(DesignOptimisationKind())
register_kind(CriticalRatesKind())
register_kind(ResonanceKind())
register_kind(ResonanceMapKind())
register_kind(OrbitDecayKind())
register_kind(BdotKind())
register_kind(BdotSynthesisKind())
register_kind(HysteresisKind())
register_kind(MagnetometerCouplingKind())

__all__ = [
    "KINDS",
    "AlphaMaxCdfKind",
    "BdotKind",
    "BdotSynthesisKind",
    "CriticalRatesKind",
    "DesignBoundKind",
    "DesignOptimisationKind",
    "HysteresisKind",
    "KindOutputs",
    "MagnetometerCouplingKind",
    "MomentCharacteristicKind",
    "OrbitDecayKind",
    "ResonanceKind",
    "ResonanceMapKind",
    "RunContext",
    "StudyKind",
    "TorqueRatioKind",
    "TrajectoryKind",
    "register_kind",
]
