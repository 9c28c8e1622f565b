"""Why the controller holds: a closed set of reasons, each with the input it concerns and a
detail for people.

Processes read a hold from its typed form (policy_node's /diagnostics: `hold_reason`,
`hold_input`, and per key the counters `hold.<key>` of held ticks and `holds.<key>` of
separate holds), never from log text: rewording a detail changes no table.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class HoldReason(Enum):
    """The value is the diagnostics key."""

    WAITING = "waiting"            # an input has not arrived since reset or activation
    REARMING = "rearming"          # inputs valid again: counting valid ticks at rest
    STALE = "stale"                # an input's last message is older than its timeout
    INVALID = "invalid"            # an input's last message could not be used
    JUMPED = "jumped"              # an input moved further than the robot can in its interval
    CLOCK_JUMPED = "clock_jumped"  # the clock went backwards (sim time reset)
    TRACKING = "tracking_error"    # the arm is far from the last setpoint (moved externally)
    BAD_OUTPUT = "bad_output"      # the policy's action was non-finite or refused
    ROBOT_FAULT = "robot_fault"    # the robot stopped itself (a reflex, a user stop)

    @property
    def expected(self) -> bool:
        """Part of normal operation (start-up, re-arming): logged as info, not as an error."""
        return self in (HoldReason.WAITING, HoldReason.REARMING)


@dataclass(frozen=True)
class Hold:
    """reason: the closed-set kind; input: the input it concerns ('' if none: a name from the
    observation rule's closed set); detail: a sentence for people."""

    reason: HoldReason
    detail: str
    input: str = ""

    @property
    def key(self) -> str:
        """The counter key: 'stale.joint_states', 'tracking_error', ..."""
        return f"{self.reason.value}.{self.input}" if self.input else self.reason.value

    def __str__(self) -> str:
        return self.detail
