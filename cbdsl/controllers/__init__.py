"""The control basis: the controller interface and the built-in controllers.

Only the light interface is exported here, so that the composition layer (and
``cbdsl check``) can import it without Pinocchio or numba. The built-in
controllers live in their own modules: :mod:`cbdsl.controllers.harmonic` (H),
:mod:`cbdsl.controllers.manipulability` (M) and :mod:`cbdsl.controllers.gripper`
(G). What makes each a *type* of the language (its name, arity, keywords,
checks and build) is one :class:`cbdsl.binding.ControllerType`
(:mod:`cbdsl.binding.builtin`); a package adds a type the same way.
"""

from cbdsl.controllers.controller import Controller, Evaluation, Observation, Status

__all__ = ["Controller", "Evaluation", "Observation", "Status"]
