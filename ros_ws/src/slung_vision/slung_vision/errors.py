"""The exception types of slung_vision."""


class SlungVisionError(ValueError):
    """Bad input to slung_vision: a missing, corrupt or empty video, or a bad option.

    It derives from ValueError; the message names the file or option and what is wrong.
    """


class RefusedToGuess(SlungVisionError):
    """The video does not support an answer, and guessing one would give wrong angles.

    ``detector: auto`` found nothing that moves like a pendulum, or the pivot
    calibration's centroids do not span the arc. The message says why and what to
    give instead; ``slung-track`` exits with :data:`EXIT_REFUSED` (not the 2 of a bad
    option).
    """


#: Exit status of ``slung-track`` when it refuses to guess (:class:`RefusedToGuess`).
EXIT_REFUSED: int = 3

#: Exit status of ``slung-track --strict`` when the quality report raised a flag that
#: puts the angles in doubt (see :data:`slung_vision.quality.STRICT_FLAGS`).
EXIT_FLAGGED: int = 4
