"""The composition operators ◁ ; → ⇌: how bound controllers combine into one command."""

from cbdsl.composition.sequence import (
    Link,
    SequenceMachine,
    SequenceState,
    StepOutcome,
    Transition,
)

__all__ = ["Link", "SequenceMachine", "SequenceState", "StepOutcome", "Transition"]
