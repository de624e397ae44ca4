"""The one exception type of slung_sim."""


class SlungSimError(ValueError):
    """Bad input to slung_sim: a parameter, a geometry, a bag or a run that failed.

    It derives from ValueError so that callers that only know the standard library
    still catch it; the message always names the offending quantity and its value.
    """
