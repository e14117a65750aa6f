"""Exception types of cdpr-bench: every bad input raises one of these with a message naming it."""


class CdprError(ValueError):
    """Base class of all errors about bad input to cdpr-bench (the CLI prints these as one line)."""


class RobotFileError(CdprError):
    """A robot description (TOML file or dict) is malformed; the message names the field."""


class LengthsError(CdprError):
    """Cable lengths are NaN, infinite, non-positive, wrongly counted or unreachable."""


class PoseGenerationError(CdprError):
    """The random feasible pose generator was given bad arguments or could not find poses."""


class PoseError(CdprError):
    """A pose or cable tensions given as input are malformed, or the pose is no equilibrium."""
