"""Why a walk can stop early: the failure reasons the simulator reports (``Failure.reason``)."""

KNEE_HYPEREXTENSION = "knee hyperextension"
SCUFF = "scuff"
FALL = "fall"
NO_TOUCHDOWN = "no touchdown"
NON_FINITE = "non-finite state"
#: On a floor with friction: the stance foot's normal force reached 0; the foot could neither roll nor slide.
LIFTOFF = "lift-off"
SLIP = "friction paradox"
#: Every reason a walk can stop early (``Failure.reason``).
FAILURE_REASONS = (KNEE_HYPEREXTENSION, SCUFF, FALL, NO_TOUCHDOWN, NON_FINITE, LIFTOFF, SLIP)
