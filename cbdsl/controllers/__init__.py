"""The control basis: the controller interface and the built-in controller types.

Only the light interface is exported here, so that the composition layer (and
``cbdsl check``) can import it without Pinocchio or numba. The built-in types
live in their own modules: :mod:`cbdsl.controllers.harmonic` (H),
:mod:`cbdsl.controllers.manipulability` (M) and :mod:`cbdsl.controllers.gripper` (G).
"""

from cbdsl.controllers.controller import Controller, Evaluation, Observation, Status

__all__ = ["Controller", "Evaluation", "Observation", "Status"]
