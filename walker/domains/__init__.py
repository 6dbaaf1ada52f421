"""The walk as a hybrid system of contact domains: rolling, sliding and double support, one class each.

See :mod:`kneewalker.walker.domains.base` for what a domain gives and :mod:`kneewalker.walker.domains.graph`
for how they connect.
"""

from kneewalker.walker.domains.base import ContactDomain, FloatingStateDomain, Guard
from kneewalker.walker.domains.double_support import LIFTOFF_MARGIN, SEPARATION_SPEED, DoubleSupport
from kneewalker.walker.domains.graph import DOMAINS, Edge, domain_class, edges, mermaid
from kneewalker.walker.domains.rolling import RollingSupport
from kneewalker.walker.domains.sliding import SlidingSupport

#: The rolling domain (it has no parameters: one instance serves every walk).
ROLLING = RollingSupport()
#: The double-support domain (no parameters either).
DOUBLE_SUPPORT = DoubleSupport()

__all__ = ["DOMAINS", "DOUBLE_SUPPORT", "LIFTOFF_MARGIN", "ROLLING", "SEPARATION_SPEED",
           "ContactDomain", "DoubleSupport", "Edge", "FloatingStateDomain",
           "Guard",
           "RollingSupport", "SlidingSupport", "domain_class", "edges", "mermaid"]
