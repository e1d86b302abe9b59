"""Rerun recordings: the recorder, its layout and blueprint, the recording process, live
streaming, and replay (reading, comparing, and re-flying through registered re-flyers).

:class:`RecordingError` is the one error of all of them (defined here, with the standard
library only, so that the recording process's module, which imports nothing else, shares it).
"""


class RecordingError(ValueError):
    """A recording that cannot be written or read (missing, truncated, damaged, foreign), or the
    recording process that failed writing one (its message names the error it raised)."""
