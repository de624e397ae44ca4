"""The one exception type of slung_vision."""


class SlungVisionError(ValueError):
    """Bad input to slung_vision: a missing, corrupt or empty video, or a bad option.

    It derives from ValueError; the message names the file or option and what is wrong.
    """
