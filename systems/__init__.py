"""Drake systems of arplace-drake (installed as ``arplace_drake.systems``)."""

from arplace_drake.systems.arplace_system import ArplaceSystem
from arplace_drake.systems.cup_localizer import CupCamera, CupLocalizer

__all__ = ["ArplaceSystem", "CupCamera", "CupLocalizer"]
